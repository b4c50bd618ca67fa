# One contact on the tool at one instant. Tool frame: origin at the centre of the mount,
# the tool plate in its x-y plane, z normal to the plate. SI units.
geometry_msgs/Point point      # contact point on the tool, tool frame (m)
geometry_msgs/Vector3 force    # force applied TO the tool at that point, tool frame (N)
