# Run phase and end reason of the plant, with per-topic published counts.

uint8 PHASE_STARTING = 0          # reserved: the plant publishes nothing before the graph connects
uint8 PHASE_RUNNING = 1           # integrating
uint8 PHASE_FINISHED = 2          # run over; end_reason says why

uint8 END_NONE = 0                # still running
uint8 END_STOPPED = 1             # the vehicle came to rest
uint8 END_TIME_LIMIT = 2          # simulated time limit reached
uint8 END_FAULT = 3               # the plant hit a fault; detail says which
uint8 END_DISTANCE = 4            # distance limit reached
uint8 END_INTERRUPTED = 5         # stopped by SIGINT or SIGTERM before the end; the published counts are final

std_msgs/Header header            # stamp: simulated time
uint8 phase                       # one of PHASE_* (-)
uint8 end_reason                  # one of END_* (-)
string detail                     # human-readable detail of the end reason
uint64 step                       # control step index (-)
string[] topics                   # resolved names of the topics the plant publishes
uint64[] published                # messages published on each topic so far, this message included (-)
