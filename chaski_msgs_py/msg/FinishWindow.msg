# Window update for a running goal of agent's robot: be done between lo and hi (plan time).
uint16 protocol_version
string plan_hash
string agent
string activity
float64 lo
float64 hi
