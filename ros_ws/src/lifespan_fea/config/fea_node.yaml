# fea_node parameters (defaults). Run: ros2 run lifespan_fea fea_node --ros-args --params-file <this file>
fea_node:
  ros__parameters:
    tool: tool1                 # default tool: built-in id or tool YAML path
    mesh_size_m: 0.0035         # target element edge length, m
    cache_dir: ''               # '' = $LIFESPAN_CACHE_DIR or ~/.cache/lifespan_fea
    rul_cap: 1.0e12             # RUL reported when a history does no damage
    contact_tolerance_m: 0.002  # how far off the outline a contact may lie, m
    goodman: false              # Goodman mean-stress correction
    endurance_limit_pa: 0.0     # 0 = no endurance limit
    ledger_path: ''             # damage ledger for ~/record_execution ('' = disabled)
    precompute_builtin: true    # prepare all built-in tools at start-up
    max_cached_tools: 16
    frame_id: tool
    full_damage_map: false      # true: element_damage + markers (~0.2 s instead of ~7 ms)
    materials_file: ''          # '' = the shipped materials file
