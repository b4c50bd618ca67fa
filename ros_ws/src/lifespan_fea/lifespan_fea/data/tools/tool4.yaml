# Tool4: an inverted F (a spine with a long arm at its far end and a short arm halfway,
# both to the -x side) with a thicker handle region. Tool frame: origin at the centre of
# the mount, +y towards the head.
name: tool4
thickness: 0.005
material: asa
regions:
  - polygon: [[-0.015, -0.020], [0.015, -0.020], [0.015, 0.070], [-0.015, 0.070]]   # handle
    thickness: 0.010
  - polygon: [[-0.007, 0.070], [0.007, 0.070], [0.007, 0.170], [-0.007, 0.170]]     # spine
  - polygon: [[-0.090, 0.156], [-0.007, 0.156], [-0.007, 0.170], [-0.090, 0.170]]   # long arm
  - polygon: [[-0.055, 0.110], [-0.007, 0.110], [-0.007, 0.120], [-0.055, 0.120]]   # short arm
mount:
  polygon: [[-0.015, -0.020], [0.015, -0.020], [0.015, 0.020], [-0.015, 0.020]]
