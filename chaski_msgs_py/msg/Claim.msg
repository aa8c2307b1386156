# chaski_core.protocol.Claim: sender proposes to execute events together at time, events[i] by performers[i].
uint16 protocol_version
string plan_hash
string sender
uint64 seq
float64 time            # plan time, seconds after the epoch
string[] events
string[] performers
int64 score             # candidates the sender counted alive with this choice
