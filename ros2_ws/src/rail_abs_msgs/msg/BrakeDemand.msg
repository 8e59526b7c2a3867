# The driver's brake demand. The plant never lets a controller command more than this.

std_msgs/Header header            # stamp: simulated time of the demand
float64 demand                    # brake demand as a fraction of full service braking, 0..1 (-)
bool emergency                    # true for an emergency brake application
float64 pressure                  # brake-cylinder pressure this demand asks for (Pa)
