# One action chunk the policy server returned, as received: vt_policy_bridge records each on
# /vt/policy/chunk with the timing of the request that produced it.
std_msgs/Header header    # stamp: when the reply arrived (node clock)
string episode_id
int64 observation_ns      # when the observation it answers was taken, node clock, nanoseconds
uint32 request_index      # the request's index on its connection (openpi counts per connection)
uint8 connection          # which of the bridge's policy_connections answered (0-based)
float64 round_trip_ms     # from sending the observation to receiving the reply
float64 infer_ms          # the server's own time for it, openpi's server_timing.infer_ms (NaN if not sent)
float64 prev_total_ms     # the server's previous request cycle, server_timing.prev_total_ms (NaN if not sent)
bool used                 # false: overtaken by a newer chunk or answering an earlier episode, discarded
uint32 horizon            # rows of actions
uint32 dim                # columns of actions
float32[] actions         # horizon x dim, row-major, as received
