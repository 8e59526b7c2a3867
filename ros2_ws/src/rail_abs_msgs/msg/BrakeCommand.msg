# A controller's brake-cylinder pressure command, one entry per axle.

uint8 MODE_APPLY = 0              # pressure follows the driver's demand
uint8 MODE_HOLD = 1               # valve holds the present pressure
uint8 MODE_VENT = 2               # valve vents the cylinder

std_msgs/Header header            # stamp: simulated time at which the command was issued
builtin_interfaces/Time answers_stamp  # stamp of the TruthState this command answers
uint64 answers_step               # step index of the TruthState this command answers (-)
float64[] pressure                # commanded cylinder pressure per axle (Pa), 0 <= pressure <= demand
uint8[] mode                      # valve mode per axle, one of MODE_* (-)
