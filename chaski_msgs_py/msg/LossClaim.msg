# chaski_core.protocol.LossClaim: the sender claims agent lost is gone from time on.
uint16 protocol_version
string plan_hash
string sender
uint64 seq
float64 time            # plan time
string lost
