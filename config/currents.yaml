# config/anywhere_noisy.yaml in a 0.15 m/s cross-track current, with the onboard current
# estimator (core.laws.current, docs/currents.md): the controller estimates the current from
# its fixes, over-ground velocities, wrench and model, counteracts it, or declines.
# A layer over the built-in defaults (Section 4, SIRENE).
/**:
  ros__parameters:
    actuation:
      filter_cutoff: 1.0  # [rad/s] first-order filter of Section 4, stage 2
    stage1:
      V_d: 1.6438       # [m/s] the paper's cruise speed (config/paper.yaml)
    initial:            # behind the station
      x: 10.0           # [m]
      y: -100.0         # [m]
      yaw_deg: 90.0     # [deg] heading at the station
    noise:
      enabled: true     # Section 4: 1 m, 0.1 m/s, 0.5 deg/s, sampled at 10 Hz (defaults)
      seed: 1
    current:            # the plant's truth only (plant_simulator's block in the node graph)
      speed: 0.15       # [m/s] 73 % of the sway authority limit (0.2066 m/s, Table I), towards
                        # world +x (direction_deg 0, the default): across the docking path
    sim:
      t_max: 900.0      # [s] 600 s or longer when a decline needs it (docs/currents.md)
    approach:           # docking from anywhere (ours), docs/anywhere.md
      mode: anywhere
    usbl:               # the controller's use of its fixes: station observer, core/laws/observer.py
      observer_rate: 0.3          # [1/s] midpoint bandwidth (0 = fixes as they are)
      observer_bearing_rate: 0.05 # [1/s] baseline direction bandwidth (0 = as measured)
    estimator:          # the controller's onboard current estimate (core.laws.current)
      enabled: true     # its other parameters' defaults are the measured design (docs/currents.md)
