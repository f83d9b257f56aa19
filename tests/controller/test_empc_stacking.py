"""The EMPC's stacking as a compiled casadi Function (controller.empc.stacking_function): on
the 14 recorded EMPC problems it gives, bit for bit, the QP a plain numpy construction of the
module docstring's equations gives (Kronecker products with Gbar = I_N (x) [I3 ... I3]), and
DAQP's answers on both are the same bits; the DAQP rows (A in C order, clipped bounds) are
the same rows."""

import numpy as np
import pytest

from controller.contact_qp import grasp_constraints
from controller.qp import DAQPSolver

from .qp_fixture import N_EMPC, empc_law, grasp, mpc_qp, solve

LAW = empc_law()


def numpy_stacked(qp: dict, g) -> dict:
    """H = Gbar' H Gbar + eps I, g = Gbar' g, C = [C Gbar; Gbar; I_N (x) Cp], bounds
    stacked alike (numpy, as the law built it before the port)."""
    N, n = LAW.N, LAW.n
    Gbar = np.kron(np.eye(N), np.tile(np.eye(3), (1, n)))
    Cp, lp, up = grasp_constraints(g, LAW.cp)
    return {"H": Gbar.T @ qp["H"] @ Gbar + LAW.reg * np.eye(LAW.nv), "g": Gbar.T @ qp["g"],
            "C": np.vstack([qp["C"] @ Gbar, Gbar, np.kron(np.eye(N), Cp)]),
            "l": np.concatenate([qp["l"], qp["lb"], np.tile(lp, N)]),
            "u": np.concatenate([qp["u"], qp["ub"], np.tile(up, N)])}


@pytest.mark.parametrize("i", range(N_EMPC))
def test_the_stacked_qp_is_the_numpy_constructions_bit_for_bit(i):
    want = numpy_stacked(mpc_qp("empc", i), grasp("empc", i))
    got = LAW.stacked(mpc_qp("empc", i), grasp("empc", i))
    for k, v in want.items():
        assert got[k].shape == v.shape and np.array_equal(got[k], v), k
    assert got["C"].flags.c_contiguous  # the rows as DAQP takes them, no copy
    np.testing.assert_array_equal(got["lo"], np.clip(want["l"], -DAQPSolver.BIG,
                                                     DAQPSolver.BIG))
    np.testing.assert_array_equal(got["hi"], np.clip(want["u"], -DAQPSolver.BIG,
                                                     DAQPSolver.BIG))


@pytest.mark.parametrize("i", range(0, N_EMPC, 3))
def test_the_answers_are_the_same_bits(i):
    """The law's solve of the stacked QP and DAQP on the numpy QP (its own solver,
    controller.qp through qp_fixture.solve) give the same forces and status."""
    want = solve("daqp", numpy_stacked(mpc_qp("empc", i), grasp("empc", i)))
    law = empc_law()
    res = law.solve_stacked(law.stacked(mpc_qp("empc", i), grasp("empc", i)))
    assert res.solved == want.solved and res.status == want.status
    np.testing.assert_array_equal(res.plan.ravel(), want.x)
    np.testing.assert_allclose(res.u, res.forces.sum(axis=0), rtol=0, atol=1e-12)  # G f_0
