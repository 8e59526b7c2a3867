# One supervision event raised by the plant's emulation of the brake unit's safety monitor.

uint8 STALE_COMMAND = 1           # no fresh command within the timeout: valve back to the driver's demand
uint8 VENT_TIMEOUT = 2            # axle vented continuously past the maximum vent time: valve back to demand
uint8 COMMAND_REJECTED = 3        # command refused (NaN, inf, negative, wrong axle count, unknown mode): valve at the driver's demand
uint8 COMMAND_CLAMPED = 4         # command clamped into [0, demand]
uint8 RELEASED = 5                # supervision ended: the controller has the valve again

uint8 kind                        # one of the constants above (-)
uint32 axle                       # axle index the event concerns (-)
float64 value                     # offending value: command age (s), vent time (s) or commanded pressure (Pa)
string detail                     # human-readable explanation
