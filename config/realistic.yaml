# A real USBL (issue 6): 1 Hz pings, left then right, acoustic delay, 10 % dropouts,
# 2 % wild points of 10 m, 0.5 m noise; the controller at 10 Hz propagates and gates
# the fixes and goes to its safe state on stale or bad input. Docking from anywhere.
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
    initial:            # behind the station
      x: 10.0           # [m]
      y: -100.0         # [m]
      yaw_deg: 90.0     # [deg] heading at the station
      u: 1.0            # [m/s]
      v: 0.0            # [m/s]
      w: 0.0            # [rad/s]
    noise:
      enabled: true
      usbl_std: 0.5       # [m] per axis, each fix
      velocity_std: 0.1   # [m/s]
      yaw_rate_std_deg: 0.5  # [deg/s]
      heading_std_deg: 0.0   # [deg]
      rate_hz: 10.0       # [Hz] noise sample rate (not in the paper)
      seed: 1
    current:
      x: 0.0            # [m/s]
      y: 0.0            # [m/s]
    sim:
      dt: 0.01          # [s]
      t_max: 600.0      # [s]
      control_rate_hz: 10.0  # [Hz] the controller rate onboard
      continuous: false      # offline too: the command held over a control period (ZOH)
    approach:           # docking from anywhere (ours), docs/anywhere.md
      mode: anywhere
      lateral_offset: 40.0    # [m] homing path beside the docking path
      staging_distance: 60.0  # [m] l_x ahead of the dock that ends homing
      lx_filter_rate: 0.2     # [1/s] hand-over l_x, |l_y| filter bandwidth
      handover_lateral: 50.0  # [m] hand over only within this |l_y| (> lateral_offset)
      side_settle: 10.0       # [s] homing side follows the fixes this long (10 fixes at 1 Hz)
    usbl:               # the sensor (simulator) and the controller's use of its fixes
      rate_hz: 1.0            # [Hz] ping rate
      sequential: true        # left, then right half a period later
      travel_time: true       # delivered after the round trip 2 r / c, stamped at the ping
      sound_speed: 1500.0     # [m/s]
      dropout_prob: 0.1       # [-]
      outlier_prob: 0.02      # [-]
      outlier_size: 10.0      # [m]
      propagate: true         # carry fixes to the step time with the body velocities
      gate: 3.0               # [m] reject fixes this far from the prediction
      gate_growth: 1.0        # [m/s] gate growth with the age of the last accepted fix
      max_rejects: 3          # [-] then re-acquire
      observer_rate: 0.3          # [1/s] station observer: midpoint bandwidth (core/laws/observer.py)
      observer_bearing_rate: 0.05 # [1/s] station observer: baseline direction bandwidth
    safety:
      usbl_timeout: 3.0       # [s]
      velocity_timeout: 1.0   # [s]
      frame_id: base_link     # the body frame of every node
      min_baseline_ratio: 0.25  # [-]
      overshoot_margin: 2.0   # [m]
