"""The laws of both papers: box model, NESO, MPC, contact QP, EMPC, admittance, estimation."""
