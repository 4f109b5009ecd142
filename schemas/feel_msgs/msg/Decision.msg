# The decision state after one contact of a live exploration episode:
# the posterior, what the policy saw, and where it goes next (or what it
# decided). Enough to re-derive and check every decision from the recorded
# contacts.

std_msgs/Header header

# Episode index within the session, from 0.
uint32 episode

# Contacts made so far in this episode, from 1.
uint32 step

# contact_index of this step's /feel/contact markers.
uint32 contact_index

# Location (sensorimotor state) of this step's contact.
uint8 location_index

# Exploration policy and belief threshold.
string policy
float64 threshold

# Class names, and P(class | contacts so far), one per class.
string[] classes
float64[] posterior

# Interestingness I_t(s) of every location after this contact; empty when
# the policy does not use it.
float64[] interestingness

# True once the episode has decided (threshold crossed or cap reached).
bool done
bool capped

# Next location to touch, or -1 when done.
int16 next_location

# The decided class when done, else empty.
string decided_class

# The reading of the prediction error (Eq. 9) the interestingness is built
# on, and the perception the posterior comes from ("located" or
# "what-where"). Recordings made before these fields existed lack them: read
# as "located", "located".
string reading
string perception

# What-where perception: the most probable yaw offset of the object, in
# location steps, for the MAP class; 0 under located perception.
int16 yaw_offset
