# chaski_core.protocol.Ready: the sender's robot finished the work of the activity ending at event.
uint16 protocol_version
string plan_hash
string sender
string event
float64 time            # plan time
