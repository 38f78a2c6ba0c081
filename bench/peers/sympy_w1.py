"""SymPy baseline for W1, adapted from ../shared/peers/sympy_w1.py for shearfree's benchmark.

The computation is the same (symbolic derivation, lambdify to numpy with common-subexpression
elimination). Changes: points from a file written by `shearfree bench`, the first SAMPLE outputs
written back for the accuracy comparison, peak resident memory reported.
Usage: python3 sympy_w1.py POINTS N SAMPLE OUT_W1"""
import json, resource, sys, time
import numpy as np, sympy as sp
r, z = sp.symbols('r z', positive=True)
Rs, H, W0, z0, rho_g, mu, nu = 1.0, 0.6, 0.08, 0.02, 1.0, 0.4, 1.0
Rc = Rs*(1-(z/Rs)**sp.Rational(5, 2)); W = W0*((z+z0)/H)**sp.Rational(2, 5)
om = sp.erfc((r-Rc)/W)/2
wr, wz = sp.diff(om, r), sp.diff(om, z)
th = sp.atan2(wz, -wr)
s, c = sp.sin(th), sp.cos(th)
d1 = lambda f: s*sp.diff(f, r)+c*sp.diff(f, z)
d3 = lambda f: -c*sp.diff(f, r)+s*sp.diff(f, z)
k1 = d1(th); k3 = d3(th)
P = rho_g*(H-z); Pp = nu*P; tau = mu*P
R1 = d1(Pp)+(P-Pp)*(k3-s/r)+rho_g*c
R2 = d3(tau)+(k1-2*c/r)*tau
R3 = d3(P)+(P-Pp)*k1+rho_g*s
exprs = [th, k1, k3, R1, R2, R3]
path, N, K, out1 = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
a = np.fromfile(path, dtype='<f8')
rv, zv = a[:N], a[N:2*N]
g = sp.lambdify((r, z), exprs, modules=['numpy', 'scipy'], cse=True)
g(rv[:10], zv[:10])
t4 = float('inf')
for _ in range(2):
    t = time.perf_counter(); out = g(rv, zv); t4 = min(t4, time.perf_counter()-t)
cols = np.stack([np.broadcast_to(np.asarray(o, dtype=float), (N,)) for o in out], axis=1)
np.asarray(cols[:K], dtype='<f8').tofile(out1)
print(json.dumps({"peer": "sympy-lambdify-cse", "version": sp.__version__, "w1_points_per_s": N/t4,
                  "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss*1024}))
