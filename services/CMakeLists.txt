# The capture daemon stagecapd arrives with the service issue (TBB flow graph,
# ZeroMQ publisher); nothing is built here yet.
