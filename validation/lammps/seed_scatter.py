"""Are the error bars honest? The scatter of the seeds of each case against
the standard errors the runs state, pooled over the cases of a
cross-check (validation/lammps/full/runs.csv by default).

    python3 validation/lammps/seed_scatter.py [runs.csv]

For each code and quantity: sum over cases of (n-1) s^2 / <e^2> (s^2 the
sample variance of the n seed means, <e^2> their mean squared stated error)
over the degrees of freedom: 1 when the errors are honest, below 1 when
they are too large, above when too small.
"""
import csv, collections, math, sys
path = sys.argv[1] if len(sys.argv) > 1 else "validation/lammps/full/runs.csv"
rows = list(csv.DictReader(open(path)))
g = collections.defaultdict(list)
for r in rows:
    g[(r['code'], r['quantity'], r['mu_p'], r['I'])].append((float(r['mean']), float(r['stderr'])))
pooled = collections.defaultdict(lambda: [0.0, 0, []])
for (code, q, mup, I), v in g.items():
    n = len(v)
    if n < 2: continue
    m = sum(x for x, _ in v) / n
    var = sum((x - m) ** 2 for x, _ in v) / (n - 1)
    stated = sum(e * e for _, e in v) / n
    p = pooled[(code, q)]
    p[0] += (n - 1) * var / stated; p[1] += n - 1; p[2].append(var / stated)
print("| code | quantity | cases | dof | scatter^2 / stated^2 (pooled) | 95% range if honest | per case min-max |")
print("|---|---|---|---|---|---|---|")
for (code, q), (chi, dof, per) in sorted(pooled.items()):
    lo = 1 - 1.96 * math.sqrt(2 / dof); hi = 1 + 1.96 * math.sqrt(2 / dof)
    print(f"| {code} | {q} | {len(per)} | {dof} | {chi / dof:.2f} | {lo:.2f}-{hi:.2f} | {min(per):.2f}-{max(per):.2f} |")
