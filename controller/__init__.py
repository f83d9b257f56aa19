"""The control and estimation laws of both papers (box model, NESO, MPC, contact QP, EMPC, admittance, kinematics, contact and CoG estimation)."""
