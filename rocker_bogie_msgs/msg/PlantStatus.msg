# Health of the plant node, published at 1 Hz.
std_msgs/Header header
# Backend in use: sim or can.
string backend
# Simulated time since the last reset, in seconds.
float64 sim_time
# Simulated seconds per wall-clock second over the last status period.
float64 real_time_factor
# Wheel-voltage commands accepted and rejected (malformed) since start.
uint64 commands_accepted
uint64 commands_rejected
# Timer ticks that could not advance the physics to their target time.
uint64 overruns
# True while the command watchdog holds every motor at 0 V.
bool watchdog_active
# Timer tick jitter over the last status period: |tick interval - 1 / publish_rate_hz|, in ms.
float64 tick_jitter_p50_ms
float64 tick_jitter_p99_ms
# Timer ticks since start, and how many came more than 2 ms early or late (whole run).
uint64 ticks
uint64 ticks_late_2ms
# Command delay over the last status period (sim backend): simulated time from a wheel_voltages
# command's arrival to the physics step it acts from, in ms (p50, p99); 0 when no command came
# (and always with a hardware backend, which sends at its own rate). Added at the end: older bags,
# which carry their own definition, stay readable.
float64 command_delay_p50_ms
float64 command_delay_p99_ms
