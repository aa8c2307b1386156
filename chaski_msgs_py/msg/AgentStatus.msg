# What one agent node is doing: published at 1 Hz and on every change; also how agents join.
uint16 protocol_version
string plan_hash
string sender
string state                        # joining | ready | dispatching | observer | done | failed | stopped
builtin_interfaces/Time ready_stamp # ROS time this agent had heard every peer and its robot (the epoch rule)
builtin_interfaces/Time epoch       # ROS time of plan time 0 once fixed; zero while joining
float64 time                        # plan time of this status (NaN while joining)
uint32 candidates_alive
uint32 events_executed
uint32 events_total
uint32 dropped_malformed
uint32 dropped_foreign_hash
uint32 dropped_unknown_sender
uint32 dropped_bad_time
uint32 dropped_unknown_event
uint32 duplicates
uint32 late_claims
uint32 divergences
string last_error
