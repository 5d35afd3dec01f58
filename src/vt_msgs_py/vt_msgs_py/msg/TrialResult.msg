# The operator's verdict on one evaluation trial (an episode started with a condition), recorded
# as /vt/eval/trial in the trial's episode recording; `vt-policy eval-report` aggregates them.
std_msgs/Header header         # stamp: when it was scored (node clock)
string episode_id              # also the name of the recording folder
string task                    # task preset, e.g. transfer_tube
string condition               # evaluation condition, e.g. multi_arrows
int32 trial                    # trial number within the condition
string prompt
string[] stages                # the task's sub-stages in order, e.g. [pick, insert]
bool[] stage_success           # one per stage; all false after a collision or when not scored
bool collision                 # the robot collided with the object or the table: every stage failed
bool scored                    # false: the trial ended without a score (reports leave it out)
string note                    # the operator's free text
string outcome                 # how the episode ended: finished | stopped | failed | aborted | estopped
string end_reason
uint32 steps                   # policy steps executed
string[] intervention_reasons  # safety interventions by reason (parallel arrays)
uint32[] interventions
