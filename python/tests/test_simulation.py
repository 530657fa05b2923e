"""rodflow.Simulation: stepping, the arrays, and the numbers a run writes."""

import numpy as np
import pytest

import rodflow


@pytest.fixture(scope="module")
def prepared():
    cfg = rodflow.Config(None, ["particles.count=300", "run.strain=1.0"])
    sim = rodflow.Simulation(cfg)
    report = sim.prepare()
    return cfg, sim, report


def test_arrays_have_the_shapes_and_types(prepared):
    _, sim, _ = prepared
    n = len(sim)
    assert n == 300
    for name in ("positions", "axes", "velocities", "angular_velocities", "angular_momenta", "forces", "torques"):
        a = getattr(sim, name)
        assert a.shape == (n, 3) and a.dtype == np.float64, name
        assert np.isfinite(a).all(), name
    assert sim.orientations.shape == (n, 4)
    np.testing.assert_allclose(np.linalg.norm(sim.orientations, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(sim.axes, axis=1), 1.0, atol=1e-12)
    assert sim.ids.dtype == np.uint32 and sorted(sim.ids) == list(range(n))
    assert sim.diameters.shape == (n,)
    # 10 % polydispersity around d = 1; alpha = 2: cylinder length = d.
    assert 0.8 < sim.diameters.min() and sim.diameters.max() < 1.2
    np.testing.assert_allclose(sim.cylinder_lengths, sim.diameters, rtol=1e-12)
    lengths = sim.box["lengths"]
    assert lengths.shape == (3,)
    x = sim.positions
    # x, z in [0, L); y in [-L_y/2, L_y/2) (the mean flow is zero at y = 0).
    assert ((x[:, [0, 2]] >= 0) & (x[:, [0, 2]] < lengths[[0, 2]])).all()
    assert ((x[:, 1] >= -lengths[1] / 2) & (x[:, 1] < lengths[1] / 2)).all()


def test_prepare_then_shear(prepared):
    cfg, sim, report = prepared
    assert report["converged"]
    assert report["pressure"] == pytest.approx(cfg["shear.pressure"], rel=0.05)
    assert sim.prepared and sim.strain == 0.0 and sim.step_count == 0
    with pytest.raises(rodflow.RunError):
        sim.prepare()
    sim.step(200)
    assert sim.step_count == 200
    assert sim.strain == pytest.approx(200 * sim.dt * sim.box["shear_rate"], rel=1e-9)


def test_stress_from_the_arrays_by_hand(prepared):
    _, sim, _ = prepared
    sim.step(50)
    c = sim.contacts()
    m = len(c["overlaps"])
    assert m > len(sim)  # a dense packing: z > 2
    assert c["pairs"].shape == (m, 2) and c["pairs"].dtype == np.uint32
    assert (c["overlaps"] > 0).all()
    np.testing.assert_allclose(np.linalg.norm(c["normals"], axis=1), 1.0, atol=1e-9)
    f = c["normal_forces"] + c["tangential_forces"]
    # Normal part along the normal, mostly pushing i away from j (the
    # dashpot may pull while a contact opens: contact.clip_tensile = false);
    # the rest orthogonal to it.
    push = np.einsum("ij,ij->i", c["normal_forces"], c["normals"])
    assert (push > 0).mean() > 0.8
    np.testing.assert_allclose(np.einsum("ij,ij->i", c["tangential_forces"], c["normals"]), 0, atol=1e-12)
    # The branch vector is the minimum image of x_i - x_j.
    x = sim.positions
    i, j = c["pairs"][:, 0], c["pairs"][:, 1]
    b = sim.box
    d = x[i] - x[j]
    L = b["lengths"]
    ny = np.round(d[:, 1] / L[1])
    d[:, 0] -= ny * b["offset"]
    d -= np.round(d / L) * L * np.array([1, 0, 1]) + np.outer(ny, [0, L[1], 0])
    d[:, 0] -= np.round(d[:, 0] / L[0]) * L[0]
    np.testing.assert_allclose(d, c["branch"], atol=1e-9)
    # Virial and kinetic tensor by hand, then the Cauchy stress.
    w = np.einsum("ka,kb->ab", c["branch"], f)
    np.testing.assert_allclose(w, sim.virial(), rtol=1e-9, atol=1e-15)
    v = sim.velocities.copy()
    v[:, 0] -= b["shear_rate"] * x[:, 1]
    k = np.einsum("k,ka,kb->ab", sim.masses, v, v)
    np.testing.assert_allclose(k, sim.kinetic_tensor(), rtol=1e-6, atol=1e-15)
    sigma = -(k + w) / b["volume"]
    np.testing.assert_allclose(sigma, sim.stress(), rtol=1e-6, atol=1e-12)
    o = sim.observables()
    assert o["p_yy"] == pytest.approx(-sigma[1, 1], rel=1e-6)
    assert o["mu"] == pytest.approx(sigma[0, 1] / -sigma[1, 1], rel=1e-6)
    assert o["z"] == pytest.approx(2 * m / len(sim), rel=1e-12)
    # Forces on the grains are the sums over their contacts.
    total = np.zeros_like(x)
    np.add.at(total, i, f)
    np.add.at(total, j, -f)
    np.testing.assert_allclose(total, sim.forces, atol=1e-12)


def test_stepping_moves_the_grains_as_the_run_does(tmp_path):
    # Same configuration, same seed: the prepared Simulation is the state of
    # the run's first trajectory frame, and stepped on, that of its first row.
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    cfg = rodflow.Config(None, ["particles.count=300", "run.strain=0.3"])
    run = rodflow.run(cfg, out=tmp_path / "r", quiet=True)
    sim = rodflow.Simulation(cfg)
    report = sim.prepare()
    assert report["steps"] == run.summary["run"]["preparation_steps"]
    with gsd_hoomd.open(str(tmp_path / "r" / "trajectory.gsd")) as t:
        frame = t[0]
    assert frame.configuration.step == 0
    f = frame.particles
    # The trajectory is in identity order, single precision; y is the
    # same coordinate (x is wrapped into the tilted cell).
    order = np.argsort(sim.ids)
    np.testing.assert_allclose(f.position[:, 1], sim.positions[order, 1], atol=1e-5)
    np.testing.assert_allclose(f.velocity, sim.velocities[order], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(f.orientation, sim.orientations[order], atol=1e-6)
    np.testing.assert_allclose(f.diameter, sim.diameters[order], rtol=1e-6)
    first = run.timeseries.iloc[0]
    sim.step(int(first["step"]))
    assert sim.strain == first["strain"]
    assert sim.box["lengths"][1] == first["Ly"]
    assert sim.observables()["phi"] == first["phi"]


def test_simulation_is_independent_of_the_thread_count():
    a = rodflow.Simulation(rodflow.Config(None, ["particles.count=200", "run.threads=1"]))
    b = rodflow.Simulation(rodflow.Config(None, ["particles.count=200", "run.threads=2"]))
    a.prepare(), b.prepare()
    a.step(300), b.step(300)
    assert (a.positions == b.positions).all()
    assert (a.stress() == b.stress()).all()
