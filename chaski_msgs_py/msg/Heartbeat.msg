# chaski_core.protocol.Heartbeat: the sender is alive at time.
uint16 protocol_version
string plan_hash
string sender
float64 time            # plan time
