# One intervention of the policy bridge's safety layer (vt_policy_bridge), published on
# /vt/policy/intervention and recorded with the episode. Every occurrence is one message.
std_msgs/Header header   # stamp: when it happened (node clock); frame_id empty
string episode_id        # the episode it happened in ('' outside an episode)
string reason            # non_finite | estop | step_translation | step_rotation | workspace | joint_step | joint_limit | stale_observation | server_lost | backend_error
string detail            # what and by how much, e.g. "joint_states 412 ms old, limit 200 ms"
int32 step               # policy steps the episode had executed when it happened (-1: no episode)
