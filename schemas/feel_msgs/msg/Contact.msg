# One end of a hold window: the hand rests on the object with its fingers
# closed while its joint states are sampled. A contact's hold window is the
# /hand/joint_states samples stamped from its PHASE_START message to its
# PHASE_END message, both inclusive.

uint8 PHASE_START=0
uint8 PHASE_END=1

# Why a finger stopped closing.
uint8 STOP_FORCE_THRESHOLD=0
uint8 STOP_TRAVEL_LIMIT=1
uint8 STOP_TIMEOUT=2

# Stamped with the first (start) or last (end) sample of the hold window.
std_msgs/Header header

# Index of this contact within the session, from 0.
uint32 contact_index

# Location (sensorimotor state) index, 0-29.
uint8 location_index

# Commanded wrist yaw at this location, rad.
float64 wrist_yaw_rad

# PHASE_START or PHASE_END.
uint8 phase

# Per finger (1, 2, 3): one of the STOP_* constants.
uint8[3] finger_stop
