# Electro-hydraulic drive parameters of the 12 actuators (boom_core.plant.kinematic).
# Documented in docs/drives.md. Validated by boom_core.plant.kinematic.load_drive_params.
# Units: tau [s] spool time constant; deadband [-] normalised spool units (0..1);
# v_sat [m/s for s1..s6, rad/s for beta1..beta6] saturated speed at full spool,
# >= the velocity limit `vel` in config/boom.yaml (about 1.2x here);
# kp [1/s] position gain of the decentralised controller (kp * tau <= 0.25 keeps
# the loop tau e'' + e' + kp e = 0 at least critically damped);
# leak [m/s or rad/s] constant drift velocity (leakage, load sinking), default 0.
integration_step: 0.001      # [s] fixed internal step (1 kHz)
accel_feedforward: true      # feed tau * qdd forward through the valve lag
deadband_compensation: 1.0   # [-] fraction of the deadband the valve amplifier compensates (0 = none)
actuators:
  s1:    {tau: 0.060, deadband: 0.005, v_sat: 0.18, kp: 4.0,  leak: 0.0}
  s2:    {tau: 0.060, deadband: 0.005, v_sat: 0.18, kp: 4.0,  leak: 0.0}
  s3:    {tau: 0.060, deadband: 0.005, v_sat: 0.18, kp: 4.0,  leak: 0.0}
  s4:    {tau: 0.050, deadband: 0.005, v_sat: 0.18, kp: 5.0,  leak: 0.0}
  s5:    {tau: 0.050, deadband: 0.005, v_sat: 0.18, kp: 5.0,  leak: 0.0}
  s6:    {tau: 0.020, deadband: 0.005, v_sat: 0.24, kp: 12.0, leak: 0.0}
  beta1: {tau: 0.080, deadband: 0.005, v_sat: 0.18, kp: 3.0,  leak: 0.0}
  beta2: {tau: 0.020, deadband: 0.005, v_sat: 0.72, kp: 12.0, leak: 0.0}
  beta3: {tau: 0.020, deadband: 0.005, v_sat: 0.72, kp: 12.0, leak: 0.0}
  beta4: {tau: 0.020, deadband: 0.005, v_sat: 0.96, kp: 12.0, leak: 0.0}
  beta5: {tau: 0.020, deadband: 0.005, v_sat: 0.96, kp: 12.0, leak: 0.0}
  beta6: {tau: 0.020, deadband: 0.005, v_sat: 2.40, kp: 12.0, leak: 0.0}

# ------------------------------------------------------------------------------------------------
# The `dynamic` plant (boom_core.plant.hydraulics, boom_core.plant.dynamic; docs/drives.md, docs/dynamics.md):
# two-chamber pressure model per actuator, proportional 4/3 valves, supply, relief and
# anti-cavitation valves, friction, end stops, and the decentralised force controllers.
# SI units throughout (flows m^3/s, 1e-3/60 m^3/s = 1 L/min; pressures Pa absolute, 1e5 Pa = 1 bar).
# Bounds: boom_core.plant.hydraulics.GLOBAL_SPEC / ACTUATOR_SPEC (a value outside is refused naming the key).
hydraulic:
  integration_step: 0.001     # [s] fixed step; stable while w h <= max_w_dt at home (checked at load)
  max_w_dt: 0.5               # [-] largest admissible (natural frequency x step) of the explicit mechanics
  mechanics_refresh: 4        # [steps] mass matrix and bias forces refreshed every 4 ms (docs/dynamics.md: error vs 1)
  bulk_modulus: 1.0e+9         # [Pa] effective: mineral oil 1.6e+9 softened by hoses and ~0.5 % entrained air
  atmospheric_pressure: 1.0e+5 # [Pa] acts on the rods; forces use gauge pressures
  tank_pressure: 3.0e+5        # [Pa] return line with 2 bar back pressure (filter, cooler)
  supply_pressure: 2.8e+7      # [Pa] pressure-compensator setting, 280 bar (typical boom-truck circuits 250-300 bar)
  compensator_band: 1.0e+6     # [Pa] the pump destrokes from full flow to zero over 10 bar below the setting
  pump_flow: 0.015            # [m^3/s] 900 L/min: about 60 % of all macro cylinders at their velocity limit at once
  supply_volume: 0.02         # [m^3] 20 L of pressure line and hoses to the valve block on the turret
  system_relief: 3.0e+7        # [Pa] 300 bar, 20 bar above the compensator (it acts only if the compensator lags)
  system_relief_flow: 0.02    # [m^3/s] rated flow at relief_override above its setting (> pump_flow)
  port_relief: 3.3e+7          # [Pa] 330 bar per-port (shock) relief of every chamber trapped by a closed spool
  relief_override: 2.0e+6      # [Pa] pressure rise above the setting at the rated relief flow: pressure <= 350 bar
  valve_dp: 1.0e+6             # [Pa] rated pressure drop per metering edge of valve_flow (10 bar, datasheet convention)
  laminar_dp: 2.0e+5           # [Pa] below 2 bar across an edge the flow turns laminar (smooth orifice law)
  rated_payload: 500.0        # [kg] payload at the TCP the drive gains are designed for (reflected inertias at home)
  integral_limit: 0.5         # [-] the position integral shifts the force reference by at most 50 % of the stall force
  own_load_kp_factor: 0.3     # [-] kp scale for commands without an effort (own load estimate; docs/drives.md)
  correction_limit: 0.5       # [-] position correction kp e + z clamped to +-0.5 x the velocity limit: a drive resuming 0.05 m|rad from its command reached 2.7x the limit without it
  accel_feedforward_time: 0.02  # [s] first-order filter of the commanded acceleration in the spool-lag feedforward tau qdd: unfiltered, the controller's feedback in qdd drove beta2's hydraulic mode (18-20 Hz) to 2.5x its velocity limit in a replay of fault 12's recorded timing (docs/drives.md)
  hold_pressure: 3.0e+6        # [Pa] pressure of the unloaded chamber when the plant starts at rest (30 bar)
  friction: true              # viscous and smoothed Coulomb friction (false: none)
  deadband_compensation: 1.0  # [-] fraction of the valve overlap the amplifier compensates (as the kinematic plant)
  # Per actuator. kind: cylinder (bore, rod [m]) | rotary (displacement [m^3/rad], helical rotary actuator) |
  # motor (displacement [m^3/rad] of the motor, gear [-] motor turns per joint turn; constant chamber volume).
  # Cylinders sized so that the largest gravity load over the stroke box with 500 kg at the tool
  # (s1 724 kN, s2 1.38 MN, s3 971 kN, s4 510 kN, s5 237 kN) stays below the port relief on the piston side.
  # dead_volume_a/b [m^3] hoses + valve + end volumes (longer hoses further out on the boom);
  # valve_flow [m^3/s] rated flow per edge at valve_dp with full spool: the velocity limit of boom.yaml x 1.3
  #   with 50 bar per edge; spool_tau [s] first-order spool lag (large proportional valves 30 ms, small 15 ms);
  # deadband [-] spool overlap; relief_flow [m^3/s] port relief rated flow (3 x valve_flow: what the piston displaces when the boom coasts into a closed valve);
  # anticavitation_flow [m^3/s] check valve from tank at 1 bar (2 x valve_flow: no cavitation at full speed);
  # leakage [m^3/(s Pa)] across the piston / motor (1e-15 = 0.6 mL/min at 100 bar for a sound cylinder);
  # viscous [N s/m | N m s/rad], coulomb [N | N m] seals and bearings (~1 % of the rated force),
  # coulomb_velocity [m/s | rad/s] tanh smoothing; stop_stiffness [N/m | N m/rad], stop_damping, cushion [m | rad]
  # length of the end cushion and its cushion_damping; kp [1/s] position gain, kd [-] velocity-error gain,
  # ki [1/s^2] gain of the integral of the position error (docs/drives.md: 0.3 min(kp^2 / 4, stability bound / 4)),
  # damping_ratio [-] of the hydraulic mode by force (pressure) feedback (docs/drives.md: derivation of k_f).
  actuators:
    s1:    {kind: cylinder, bore: 0.22, rod: 0.14, dead_volume_a: 0.003, dead_volume_b: 0.003, valve_flow: 3.3e-3,
            spool_tau: 0.03, deadband: 0.005, relief_flow: 0.0099, anticavitation_flow: 6.6e-3, leakage: 1.0e-15,
            viscous: 2.0e+4, coulomb: 5.0e+3, coulomb_velocity: 0.005, stop_stiffness: 5.0e+9, stop_damping: 1.0e+7,
            cushion: 0.03, cushion_damping: 1.0e+6, kp: 5.0, kd: 0.0, ki: 0.99, damping_ratio: 0.5}
    s2:    {kind: cylinder, bore: 0.24, rod: 0.16, dead_volume_a: 0.005, dead_volume_b: 0.005, valve_flow: 3.95e-3,
            spool_tau: 0.03, deadband: 0.005, relief_flow: 0.0119, anticavitation_flow: 7.9e-3, leakage: 1.0e-15,
            viscous: 2.0e+4, coulomb: 6.0e+3, coulomb_velocity: 0.005, stop_stiffness: 5.0e+9, stop_damping: 1.0e+7,
            cushion: 0.03, cushion_damping: 1.0e+6, kp: 5.0, kd: 0.0, ki: 1.26, damping_ratio: 0.5}
    s3:    {kind: cylinder, bore: 0.22, rod: 0.14, dead_volume_a: 0.007, dead_volume_b: 0.007, valve_flow: 3.3e-3,
            spool_tau: 0.03, deadband: 0.005, relief_flow: 0.0099, anticavitation_flow: 6.6e-3, leakage: 1.0e-15,
            viscous: 2.0e+4, coulomb: 5.0e+3, coulomb_velocity: 0.005, stop_stiffness: 5.0e+9, stop_damping: 1.0e+7,
            cushion: 0.03, cushion_damping: 1.0e+6, kp: 5.0, kd: 0.0, ki: 1.71, damping_ratio: 0.5}
    s4:    {kind: cylinder, bore: 0.18, rod: 0.11, dead_volume_a: 0.008, dead_volume_b: 0.008, valve_flow: 2.2e-3,
            spool_tau: 0.025, deadband: 0.005, relief_flow: 0.0066, anticavitation_flow: 4.4e-3, leakage: 1.0e-15,
            viscous: 1.5e+4, coulomb: 3.0e+3, coulomb_velocity: 0.005, stop_stiffness: 5.0e+9, stop_damping: 1.0e+7,
            cushion: 0.03, cushion_damping: 1.0e+6, kp: 6.0, kd: 0.0, ki: 2.7, damping_ratio: 0.5}
    s5:    {kind: cylinder, bore: 0.14, rod: 0.09, dead_volume_a: 0.009, dead_volume_b: 0.009, valve_flow: 1.34e-3,
            spool_tau: 0.025, deadband: 0.005, relief_flow: 0.00402, anticavitation_flow: 2.7e-3, leakage: 1.0e-15,
            viscous: 1.0e+4, coulomb: 2.0e+3, coulomb_velocity: 0.005, stop_stiffness: 5.0e+9, stop_damping: 2.0e+6,
            cushion: 0.03, cushion_damping: 5.0e+5, kp: 6.0, kd: 0.0, ki: 2.7, damping_ratio: 0.5}
    s6:    {kind: cylinder, bore: 0.04, rod: 0.025, dead_volume_a: 5.0e-4, dead_volume_b: 5.0e-4, valve_flow: 1.46e-4,
            spool_tau: 0.015, deadband: 0.005, relief_flow: 0.000438, anticavitation_flow: 2.9e-4, leakage: 1.0e-15,
            viscous: 500.0, coulomb: 200.0, coulomb_velocity: 0.02, stop_stiffness: 5.0e+6, stop_damping: 1.0e+4,
            cushion: 0.02, cushion_damping: 5.0e+3, kp: 12.0, kd: 0.0, ki: 10.8, damping_ratio: 0.5}
    beta1: {kind: motor, displacement: 5.6e-5, gear: 250.0, dead_volume_a: 0.004, dead_volume_b: 0.004, valve_flow: 1.22e-3,
            spool_tau: 0.03, deadband: 0.005, relief_flow: 0.00366, anticavitation_flow: 2.4e-3, leakage: 1.0e-13,
            viscous: 1.0e+4, coulomb: 5.0e+3, coulomb_velocity: 0.005, stop_stiffness: 5.0e+9, stop_damping: 1.0e+7,
            cushion: 0.05, cushion_damping: 1.0e+6, kp: 2.5, kd: 0.0, ki: 0.45, damping_ratio: 0.5}
    beta2: {kind: rotary, displacement: 1.2e-3, dead_volume_a: 5.0e-4, dead_volume_b: 5.0e-4, valve_flow: 4.2e-4,
            spool_tau: 0.015, deadband: 0.005, relief_flow: 0.00126, anticavitation_flow: 8.4e-4, leakage: 5.0e-15,
            viscous: 20.0, coulomb: 50.0, coulomb_velocity: 0.02, stop_stiffness: 1.0e+7, stop_damping: 2.0e+4,
            cushion: 0.05, cushion_damping: 2.0e+3, kp: 12.0, kd: 0.0, ki: 10.8, damping_ratio: 0.5}
    beta3: {kind: rotary, displacement: 1.2e-3, dead_volume_a: 5.0e-4, dead_volume_b: 5.0e-4, valve_flow: 4.2e-4,
            spool_tau: 0.015, deadband: 0.005, relief_flow: 0.00126, anticavitation_flow: 8.4e-4, leakage: 5.0e-15,
            viscous: 20.0, coulomb: 50.0, coulomb_velocity: 0.02, stop_stiffness: 5.0e+6, stop_damping: 1.0e+4,
            cushion: 0.05, cushion_damping: 2.0e+3, kp: 12.0, kd: 0.0, ki: 10.8, damping_ratio: 0.5}
    beta4: {kind: rotary, displacement: 3.0e-4, dead_volume_a: 2.0e-4, dead_volume_b: 2.0e-4, valve_flow: 1.4e-4,
            spool_tau: 0.015, deadband: 0.005, relief_flow: 0.00042, anticavitation_flow: 2.8e-4, leakage: 5.0e-15,
            viscous: 5.0, coulomb: 10.0, coulomb_velocity: 0.05, stop_stiffness: 5.0e+4, stop_damping: 100.0,
            cushion: 0.05, cushion_damping: 50.0, kp: 12.0, kd: 0.0, ki: 10.8, damping_ratio: 0.5}
    beta5: {kind: rotary, displacement: 4.0e-4, dead_volume_a: 2.0e-4, dead_volume_b: 2.0e-4, valve_flow: 1.86e-4,
            spool_tau: 0.015, deadband: 0.005, relief_flow: 0.000558, anticavitation_flow: 3.7e-4, leakage: 5.0e-15,
            viscous: 5.0, coulomb: 20.0, coulomb_velocity: 0.05, stop_stiffness: 4.0e+5, stop_damping: 800.0,
            cushion: 0.05, cushion_damping: 200.0, kp: 12.0, kd: 0.0, ki: 10.8, damping_ratio: 0.5}
    beta6: {kind: motor, displacement: 2.0e-6, gear: 10.0, dead_volume_a: 8.0e-4, dead_volume_b: 8.0e-4, valve_flow: 2.33e-5,
            spool_tau: 0.015, deadband: 0.005, relief_flow: 6.99e-05, anticavitation_flow: 4.7e-5, leakage: 1.0e-13,
            viscous: 0.5, coulomb: 2.0, coulomb_velocity: 0.05, stop_stiffness: 3.0e+4, stop_damping: 60.0,
            cushion: 0.1, cushion_damping: 20.0, kp: 12.0, kd: 0.0, ki: 10.8, damping_ratio: 0.5}
