# What one node did during a run, published once when it stops (on /run_report).
std_msgs/Header header

string node                   # node name
string[] topics               # topics this node published
uint64[] published            # messages published on each of topics
string[] input_topics         # topics this node subscribed to
uint64[] received             # messages accepted on each of input_topics
uint64[] dropped              # messages dropped (invalid or unexpected) on each of input_topics
string status                 # "ok" or the error that ended the node's run
string[] faults               # every trip of the run: "<t> s: <reason>" (", cleared at <t> s" once reset)
string[] metric_names         # node-specific end-of-run figures (e.g. final_slider_position)
float64[] metric_values       # their values, SI units
