# Health and bookkeeping of the guidance node, published periodically.

# stamp = simulation time of publication.
std_msgs/Header header

uint8 active_source         # 1 (enum), AlphaCommand.SOURCE_* currently flown
uint32 active_plan_id       # 1 (id), plan in use; 0 when none
float64 plan_age            # s, sim time since the active plan's state; -1 when none
float64 last_solve_time     # s, wall-clock time of the last solve

uint32 plans_accepted       # 1 (count), plans that became active
uint32 plans_rejected       # 1 (count), plans discarded (e.g. failed checks)
uint32 solve_failures       # 1 (count), solves that ended with STATUS_FAILED
uint32 solve_timeouts       # 1 (count), solves stopped by the time limit
uint32 solve_exceptions     # 1 (count), solves that raised
uint32 invalid_states       # 1 (count), VehicleState messages rejected as invalid
uint32 stale_states         # 1 (count), times the state input went stale

bool state_stale            # 1 (flag), true while no fresh VehicleState arrives
string last_event           # human-readable description of the last notable event
