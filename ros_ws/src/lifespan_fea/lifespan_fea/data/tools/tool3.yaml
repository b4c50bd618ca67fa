# Tool3: a double-T (a top and a bottom cross-bar joined by a stem) with the handle offset
# from the stem's axis. Tool frame: origin at the centre of the mount, +y towards the head.
name: tool3
thickness: 0.006
material: asa
regions:
  - polygon: [[-0.015, -0.020], [0.015, -0.020], [0.015, 0.060], [-0.015, 0.060]]   # handle
    thickness: 0.008
  - polygon: [[-0.085, 0.060], [0.020, 0.060], [0.020, 0.072], [-0.085, 0.072]]     # bottom bar
  - polygon: [[-0.040, 0.072], [-0.028, 0.072], [-0.028, 0.156], [-0.040, 0.156]]   # stem
  - polygon: [[-0.105, 0.156], [0.035, 0.156], [0.035, 0.170], [-0.105, 0.170]]     # top bar
mount:
  polygon: [[-0.015, -0.020], [0.015, -0.020], [0.015, 0.020], [-0.015, 0.020]]
