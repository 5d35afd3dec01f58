# The policy bridge's state (vt_policy_bridge), published on /vt/policy/status at status_rate_hz
# and on every episode change, and recorded with each episode.
std_msgs/Header header          # stamp: node clock
string state                    # idle | zeroing | running | finished | stopped | estopped | failed | aborted
string schema                   # observation schema (preset name or file)
string backend                  # dry_run | xarm_sdk | xarm_ros2 | sim
bool backend_connected
string backend_error            # the last backend failure ('' when none)

# the current (or last) episode; episode_id is '' before the first one
string episode_id
string task
string prompt
string condition                # evaluation condition ('' unless the episode is a trial)
int32 trial                     # trial number (-1 unless the episode is a trial)
string end_reason               # why it ended ('' while it runs)
uint32 step                     # policy steps executed
uint32 step_budget
uint32 steps_waited             # ticks without an action because no chunk was ready
uint32 steps_skipped            # async: steps of new chunks the arm had executed already from the previous one
uint32 chunks                   # chunks received
uint32 chunks_discarded         # chunks overtaken by a newer one or answering an earlier episode
uint32 server_errors            # failed requests (timeouts, error frames, malformed replies)
uint32 observation_errors       # observations that could not be built (e.g. an image encoding no policy takes)
float64 latency_estimate_ms     # async: the reply time the request timing assumes, ms
string last_hold                # why the arm last held

# safety interventions by reason: parallel arrays, the same reasons in the same order every time
string[] intervention_reasons
uint32[] episode_interventions  # in this episode
uint32[] total_interventions    # since the node started

# the policy server(s): counters summed over the connections
string policy_uri               # the primary server, ws://host:port
uint8 policy_connections        # connections configured (policy_connections)
uint8 policy_connections_open   # connections open now
float64 round_trip_ms           # the latest reply's round trip, ms (NaN before the first)
float64 infer_ms                # the server's own time for it, openpi's server_timing.infer_ms (NaN if not sent)
uint32 policy_connects
uint32 policy_timeouts
uint32 policy_server_errors
string policy_last_error
