# The controller's own view of its work, for analysis.

std_msgs/Header header            # stamp: simulated time at which the status was issued
builtin_interfaces/Time answers_stamp  # stamp of the TruthState this status answers
string controller                 # controller plugin name
float64[] slip                    # slip the controller acts on, per axle (-)
uint8[] mode                      # valve mode per axle, BrakeCommand.MODE_* (-)
float64 threshold                 # slip threshold above which the controller vents (-)
float64 hysteresis                # slip band below the threshold before it applies again (-)
bool active                       # false below the cut-out speed, where the controller passes the demand through
