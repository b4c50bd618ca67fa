# The tool loads of one control step: one LoadSample per physics substep (sim_node ~/tool_loads).
std_msgs/Header header
LoadSample[] samples
