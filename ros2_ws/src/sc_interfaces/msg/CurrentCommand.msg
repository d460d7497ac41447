# Current references of the field-oriented loop (controller -> foc).
# header.stamp: the stamp of the /joint_states sample this command answers.
std_msgs/Header header

float64 iq_ref   # q-axis (torque) current reference iq* [A]
float64 id_ref   # d-axis (field) current reference id* [A], 0 for field orientation
