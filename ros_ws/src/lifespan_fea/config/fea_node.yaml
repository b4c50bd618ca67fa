# fea_node parameters (defaults). Run: ros2 run lifespan_fea fea_node --ros-args --params-file <this file>
fea_node:
  ros__parameters:
    tool: tool1                 # default tool: built-in id or tool YAML path
    mesh_size_m: 0.0035         # target element edge length, m
    cache_dir: ''               # '' = $LIFESPAN_CACHE_DIR or ~/.cache/lifespan_fea
    rul_cap: 1.0e+12            # RUL reported when a history does no damage
    contact_tolerance_m: 0.002  # how far off the outline a contact may lie, m
    goodman: false              # Goodman mean-stress correction
    endurance_limit_pa: 0.0     # 0 = no endurance limit
    ledger_path: ''             # damage ledger for ~/record_execution ('' = disabled)
    precompute_builtin: true    # prepare all built-in tools at start-up
    max_cached_tools: 16        # prepared tool models kept in memory
    frame_id: tool              # frame of the published damage markers
    full_damage_map: false      # true: element_damage + markers (~0.2 s instead of ~5-7 ms)
    materials_file: ''          # '' = the shipped materials file
    conditioning: lowpass       # lowpass (Gaussian, fixed grid) or raw (the samples as they are)
    cutoff_hz: 5.0              # -3 dB frequency of the low-pass, Hz
    resample_hz: 200.0          # rate of the conditioned grid, Hz (>= 8 x cutoff_hz)
    stress_measure: signed      # signed (critical-plane normal stress) or von_mises
    hysteresis_gate: 0.02       # rainflow ignores excursions below this share of the range
    model: plane_stress         # plane_stress (the paper's 2-D FEA) or plate (with bending)
