std_msgs/Header header                 # stamp: sample time (host clock, device-time corrected)
string[] pads                          # e.g. ["left", "right"]
uint32 taxels_per_pad                  # N
bool normalized                        # false: baseline-subtracted microtesla; true: scaled to [-1, 1]
geometry_msgs/WrenchStamped[] taxels   # len(pads) * N, pad-major, in taxel-index order; each header.frame_id =
                                       # the pad's frame (e.g. "left_pad"); wrench.force = the taxel's 3-axis
                                       # reading in the pad frame, torque = 0
