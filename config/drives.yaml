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
