# Section 4's vehicle, station and gains, noise-free, with the docking-from-anywhere
# extension of ours: a homing leg on a virtual station, then the paper's two stages.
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
      filter_cutoff: 0.0  # [rad/s] 0 = no filter (noise-free run)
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
      enabled: false
    current:
      x: 0.0            # [m/s]
      y: 0.0            # [m/s]
    sim:
      dt: 0.01          # [s]
      t_max: 600.0      # [s]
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
