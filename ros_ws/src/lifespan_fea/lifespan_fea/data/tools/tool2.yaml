# Tool2: a broad handle with a rectangular top section (a frame), narrower at the upper
# and right sides. Tool frame: origin at the centre of the mount (the flange clamp), the
# plate in x-y, +y from the handle towards the head. Units: m.
name: tool2
thickness: 0.006
material: asa
regions:
  - polygon: [[-0.020, -0.020], [0.020, -0.020], [0.020, 0.060], [-0.020, 0.060]]   # handle
    thickness: 0.008
  - polygon: [[-0.060, 0.060], [0.060, 0.060], [0.060, 0.074], [-0.060, 0.074]]     # bottom rod
  - polygon: [[-0.060, 0.060], [-0.046, 0.060], [-0.046, 0.170], [-0.060, 0.170]]   # left rod
  - polygon: [[0.054, 0.060], [0.060, 0.060], [0.060, 0.170], [0.054, 0.170]]       # right rod (narrow)
  - polygon: [[-0.060, 0.164], [0.060, 0.164], [0.060, 0.170], [-0.060, 0.170]]     # top rod (narrow)
mount:
  polygon: [[-0.020, -0.020], [0.020, -0.020], [0.020, 0.020], [-0.020, 0.020]]
