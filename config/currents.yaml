# config/anywhere_noisy.yaml in a 0.15 m/s cross-track current, with the onboard current
# estimator (core.laws.current, docs/currents.md): the controller estimates the current from
# its fixes, over-ground velocities, wrench and model, counteracts it, or declines.
/**:
  ros__parameters:
    vehicle:            # Table I (SIRENE)
      M_u: 2234.5       # [kg]
      M_v: 2234.5       # [kg]
      J: 2000.0         # [kg m^2]
      D_u: 0.0          # [kg/s]
      D_v: 346.0        # [kg/s]
      D_w: 1427.2       # [kg m^2/s]
      D_uu: 35.4090     # [kg/m]
      D_vv: 667.5552    # [kg/m]
      D_ww: 26036.0     # [kg m^2]
    actuation:
      tau_u_max: 500.0  # [N]
      tau_v_max: 100.0  # [N]
      tau_w_max: 1500.0 # [N m]
      filter_cutoff: 1.0  # [rad/s] first-order filter of Section 4, stage 2
      filter_order: saturate_then_filter
    station:
      t_l: [1.0, 0.0]   # [m] world
      t_r: [-1.0, 0.0]  # [m] world
      suite: two_transponders
    stage1:
      V_d: 1.6438       # [m/s] not in the paper: the value that switches at t = 62.37 s
      K1: 0.01          # [1/m^2]
      K2: 0.2           # [1/s]
      K3: 0.1           # [s/m]
      K4: 2.0           # [1/s]
    stage2:
      K5: 0.025         # [1/s]
      K6: 0.5           # [1/s]
      K7: 2.0           # [1/s]
      K8: 0.5           # [1/s]
      adaptation_gain: 1.0  # [-] 1 = the paper's (31)-(32)
      v_peak: 0.2       # [m/s] peak speed of the l_xd profile (ours)
      t_min: 1.0        # [s] shortest l_xd profile
      psi_offset: 0.1   # [-] initial damping estimates = (1 + offset) x nominal
    supervisor:
      switch_range: 25.0  # [m]
      dock_range: 0.5     # [m]
      range_source: measured
    initial:            # behind the station: the paper's law alone runs away from here
      x: 10.0           # [m]
      y: -100.0         # [m]
      yaw_deg: 90.0     # [deg] heading at the station
      u: 1.0            # [m/s]
      v: 0.0            # [m/s]
      w: 0.0            # [rad/s]
    noise:
      enabled: true
      usbl_std: 1.0       # [m] per axis, each transponder
      velocity_std: 0.1   # [m/s]
      yaw_rate_std_deg: 0.5  # [deg/s]
      heading_std_deg: 0.0   # [deg]
      rate_hz: 10.0       # [Hz] noise sample rate (not in the paper)
      seed: 1
    current:            # the plant's truth only (plant_simulator's block in the node graph)
      x: 0.0            # [m/s] world x (or speed/direction_deg, not both)
      y: 0.0            # [m/s] world y
      speed: 0.15       # [m/s] 73 % of the sway authority limit (0.2066 m/s, Table I)
      direction_deg: 0.0  # [deg] flows towards world +x: across the docking path (along -y)
      rotation_rate: 0.0  # [deg/min] tidal rotation (0 = constant direction)
      strength_amplitude: 0.0  # [-] relative swing of the strength
      strength_period: 1800.0  # [s]
    sim:
      dt: 0.01          # [s]
      t_max: 900.0      # [s] the issue: 600 s "or longer if declining needs it" (docs/currents.md)
      control_rate_hz: 100.0  # [Hz] the nodes' control rate (and the offline ZOH's)
      continuous: true  # offline: the law at every RK4 stage, as in the paper
    approach:           # docking from anywhere (ours), docs/anywhere.md
      mode: anywhere
      lateral_offset: 40.0    # [m] homing path beside the docking path
      staging_distance: 60.0  # [m] l_x ahead of the dock that ends homing
      lx_filter_rate: 0.2     # [1/s] hand-over l_x, |l_y| filter bandwidth
      handover_lateral: 50.0  # [m] hand over only within this |l_y| (> lateral_offset)
      side_settle: 5.0        # [s] homing side follows the fixes this long, then fixed
    usbl:               # the controller's use of its fixes: station observer, core/laws/observer.py
      observer_rate: 0.3          # [1/s] midpoint bandwidth (0 = fixes as they are)
      observer_bearing_rate: 0.05 # [1/s] baseline direction bandwidth (0 = as measured)
    estimator:          # the controller's onboard current estimate (core.laws.current)
      enabled: true
      velocity_gain: 1.0    # [1/s] observer gain on the over-ground velocity error
      current_gain: 1.5     # [1/s] adaptation gain of the current estimate
      decline: true         # decline when the cross-track current exceeds the authority
      decline_ratio: 0.95   # [-] of the authority limit
      resume_ratio: 0.92    # [-] hysteresis, on the resume's slower low-pass
      settle_time: 30.0     # [s] no decision before the estimate has run this long
      hold_margin: 10.0     # [m] declined: hold >= switch_range + this; stage 1 committed inside
      filter_velocity: true # laws use the estimator's over-ground velocity, not the raw DVL
      decline_filter: 15.0  # [s] low-pass of the cross-track estimate the decline decides on
      resume_filter: 120.0  # [s] slower low-pass the resume decides on (from >= decline_ratio)
      commit_time: 120.0    # [s] before this, about to commit: decline from commit_ratio
      hold_time: 120.0      # [s] declined: hold at least this long before a resume
      commit_ratio: 0.8     # [-] of the authority limit (the commit gate)
      hold_sway_ratio: 0.7  # [-] declined: bow turned towards the approach, sway part <= this x limit
      guard_lateral: 0.1    # [m] stage 2 crossing guard: from this |l_y| ...
      guard_band: 0.1       # [m] ... over this band ...
      guard_standoff: 1.5   # [m] ... l_xd is held up to this far off the baseline
      lead_limit: 0.4       # [m] stage 2: l_xd leads the measured l_x by at most this (closing ~0.21 m/s)
