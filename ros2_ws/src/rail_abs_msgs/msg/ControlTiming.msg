# How the controller's answer to one state arrived, measured by the plant on the wall clock.

std_msgs/Header header            # stamp: simulated time t_k of the state answered
uint64 step                       # step index k of the state answered (-)
float64 latency                   # wall time from publishing state k to receiving its command (s); NaN if none came
bool deadline_miss                # true when no command answering state k arrived before step k+1 began
