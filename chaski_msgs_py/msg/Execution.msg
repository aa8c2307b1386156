# chaski_core.protocol.Execution: agent executed event at time (as known to sender).
uint16 protocol_version
string plan_hash
string sender
string event
float64 time            # plan time
string agent
