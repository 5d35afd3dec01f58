# What one policy episode was asked to do: the first message of its recording (/vt/policy/episode).
std_msgs/Header header     # stamp: when the episode was created (node clock)
string episode_id          # also the name of the recording folder
string prompt              # the language instruction sent with every observation
string task                # task preset, e.g. lift
string[] stages            # the task's scored sub-stages
uint32 step_budget         # policy steps before the episode ends
float64 action_scale       # factor on the motion part of each action
string condition           # evaluation condition ('' unless the episode is a trial)
int32 trial                # trial number (-1 unless the episode is a trial)
string schema              # observation schema (preset name or file)
string execution_mode      # sync | async
string delta_reference     # commanded | measured
uint8 policy_connections   # requests in flight at most
