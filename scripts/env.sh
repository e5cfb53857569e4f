# Sourced by every run script: the network rule (loopback only) and a private ROS domain.
# ROS traffic never leaves this machine, and concurrent runs do not hear each other.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  # 1..100, from this (sub)shell's own PID and bash's RANDOM: runs started one after another from
  # one interactive shell (same $$) must not share a domain while they overlap.
  export ROS_DOMAIN_ID=$(( ((BASHPID + RANDOM) % 100) + 1 ))
fi
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export PYTHONHASHSEED=0
export MPLBACKEND=Agg
