# DDS discovery on this host only: source after install/setup.bash, before `ros2 run`.
#   source install/setup.bash
#   source install/lifespan_tools/share/lifespan_tools/environment/host_discovery.sh
# It sets what lifespan-bringup sets for every graph it starts (lifespan_tools.discovery):
# ROS 2 Jazzy discovers the whole subnet when ROS_AUTOMATIC_DISCOVERY_RANGE is unset, and
# any participant there on the same domain could call a robot node's `step`.
# A wider range on purpose: LIFESPAN_DISCOVERY_RANGE=SUBNET (hardware_node then wants DDS
# security or its network_waiver). Peers beyond the range: LIFESPAN_STATIC_PEERS='a;b'.
# The domain: lifespan-bringup claims a free one per graph; with `ros2 run`, give every
# node of one graph the same ROS_DOMAIN_ID, and another graph another one.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${LIFESPAN_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_STATIC_PEERS="${LIFESPAN_STATIC_PEERS:-}"
