"""A small shear run from Python, then mu and p_yy against strain.

    python3 python/examples/mu_and_pressure.py [OUT_DIR]

Runs 300 rods (alpha = 2, mu_p = 0.4, I = 0.1) to a strain of 3 (a few
seconds), prints the steady state with its error bars, and
draws mu and p_yy / p_y against strain with the steady window shaded
(OUT_DIR/mu_and_pressure.png). Needs matplotlib: `pip install ./python[plot]`.
"""

import pathlib
import sys

try:
    import matplotlib
except ImportError:
    sys.exit("this example draws with matplotlib: pip install './python[plot]' (or pip install matplotlib)")

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import rodflow

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "runs/python-example")
cfg = rodflow.Config(
    {
        "particles": {"count": 300, "aspect_ratio": 2.0},
        "contact": {"friction": 0.4},
        "shear": {"inertial_number": 0.1},
        "run": {"strain": 3.0},
    }
)
run = rodflow.resume(out) if (out / "checkpoints").exists() else rodflow.run(cfg, out=out)

ts = run.timeseries
p_y = cfg["shear.pressure"]
start = run.summary["run"]["averaged_from_strain"]
print(f"steady state from strain {start:.2f}:")
for q in ("mu", "phi", "z", "N1_over_p", "N2_over_p"):
    print(f"  {q:10s} = {run.mean(q):.4f} +- {run.stderr(q):.4f}")

fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
a.plot(ts["strain"], ts["mu"], lw=0.8)
a.axhline(run.mean("mu"), color="k", lw=0.8)
a.set_ylabel(r"$\mu = \sigma_{xy} / p_{yy}$")
b.plot(ts["strain"], ts["p_yy"] / p_y, lw=0.8, color="C1")
b.axhline(1.0, color="k", lw=0.8)
b.set_ylabel(r"$p_{yy} / p_y$")
b.set_xlabel(r"strain $\gamma$")
for ax in (a, b):
    ax.axvspan(start, ts["strain"].iloc[-1], color="0.9", zorder=0)
a.set_title(f"{len(run.timeseries)} rows, steady window shaded")
fig.tight_layout()
fig.savefig(out / "mu_and_pressure.png", dpi=120)
print(f"figure: {out / 'mu_and_pressure.png'}")
