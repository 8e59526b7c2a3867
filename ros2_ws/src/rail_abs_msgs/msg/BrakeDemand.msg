# The driver's brake demand. The plant never lets a controller command more than this.
# A demand answers the state with its stamp and holds for the later states that come before both
# horizons below: stamp time t = sec + nanosec * 1e-9 < valid_until_time and position
# s < valid_until_distance. A driver publishes a new demand, stamped like the state it answers,
# for every state its last demand does not cover. Left at 0, the horizons cover no later state,
# so such a driver answers every state.

std_msgs/Header header            # stamp: simulated time of the demand
float64 demand                    # brake demand as a fraction of full service braking, 0..1 (-)
bool emergency                    # true for an emergency brake application
float64 pressure                  # brake-cylinder pressure this demand asks for (Pa)
float64 valid_until_time          # the demand holds for states stamped before this time (s); inf: any
float64 valid_until_distance      # ... and at positions before this distance (m); inf: any
