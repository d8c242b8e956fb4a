# Returns of a policy's evaluation episodes; published by rltsc_agent_node.
Header header
string task
string checkpoint           # what was evaluated
int64 env_steps             # of training, when evaluated during training; -1 otherwise
float64 mean
float64 std                 # population standard deviation over the episodes
float64[] returns           # one per episode
