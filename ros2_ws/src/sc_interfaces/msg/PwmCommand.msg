# Inverter duty cycles (foc -> plant), held over [t_k, t_k+1).
# header.stamp: the stamp of the DriveState sample this command answers.
std_msgs/Header header

float64 duty_a   # phase a duty cycle, in [0, 1]
float64 duty_b   # phase b duty cycle, in [0, 1]
float64 duty_c   # phase c duty cycle, in [0, 1]
