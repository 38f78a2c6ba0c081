"""JAX baseline for W1 and W2, adapted from ../shared/peers/jax_w1_w2.py for shearfree's benchmark.

The computation is the same (jit + vmap, float64, forward-mode AD: theta from grad omega,
kappa1, kappa3 from grad theta, the eq. (18) residuals; W2 the Cartesian divergence by jacfwd).
Changes: the points come from a file written by `shearfree bench` (so that every method sees the
same points), the first SAMPLE outputs are written back for the accuracy comparison, and the peak
resident memory is reported.
Usage: python3 jax_w1_w2.py POINTS N M SAMPLE OUT_W1 OUT_W2"""
import json, resource, sys, time
import numpy as np
import jax, jax.numpy as jnp
from jax.scipy.special import erfc
jax.config.update("jax_enable_x64", True)
Rs, H, W0, z0, rho_g, mu, nu = 1.0, 0.6, 0.08, 0.02, 1.0, 0.4, 1.0
def omega(r, z):
    Rc = Rs*(1-(z/Rs)**2.5); W = W0*((z+z0)/H)**0.4
    return 0.5*erfc((r-Rc)/W)
def theta(r, z):
    wr, wz = jax.grad(omega, argnums=(0, 1))(r, z)
    return jnp.arctan2(wz, -wr)
def fields(r, z):
    P = rho_g*(H-z); return nu*P, P, mu*P
def sfs_point(r, z):
    th = theta(r, z)
    dth = jax.grad(theta, argnums=(0, 1))(r, z)
    s, c = jnp.sin(th), jnp.cos(th)
    d1 = lambda g: s*g[0]+c*g[1]
    d3 = lambda g: -c*g[0]+s*g[1]
    k1, k3 = d1(dth), d3(dth)
    Pp, P, tau = fields(r, z)
    gPp = jax.grad(lambda r, z: fields(r, z)[0], argnums=(0, 1))(r, z)
    gP = jax.grad(lambda r, z: fields(r, z)[1], argnums=(0, 1))(r, z)
    gt = jax.grad(lambda r, z: fields(r, z)[2], argnums=(0, 1))(r, z)
    R1 = d1(gPp)+(P-Pp)*(k3-s/r)+rho_g*c
    R2 = d3(gt)+(k1-2*c/r)*tau
    R3 = d3(gP)+(P-Pp)*k1+rho_g*s
    return jnp.stack([th, k1, k3, R1, R2, R3])
sfs = jax.jit(jax.vmap(sfs_point))
def sigma_cart(x):
    r = jnp.sqrt(x[0]**2+x[1]**2); z = x[2]
    th = theta(r, z); s, c = jnp.sin(th), jnp.cos(th)
    er = jnp.array([x[0]/r, x[1]/r, 0.]); ep = jnp.array([-x[1]/r, x[0]/r, 0.]); ez = jnp.array([0., 0., 1.])
    e1 = s*er+c*ez; e2 = ep; e3 = -c*er+s*ez
    Pp, P, tau = fields(r, z)
    return Pp*jnp.outer(e1, e1)+P*(jnp.outer(e2, e2)+jnp.outer(e3, e3))+tau*(jnp.outer(e2, e3)+jnp.outer(e3, e2))
def div_cart_point(x):
    J = jax.jacfwd(sigma_cart)(x)
    d = jnp.einsum('ijj->i', J)
    r = jnp.sqrt(x[0]**2+x[1]**2); z = x[2]
    th = theta(r, z); s, c = jnp.sin(th), jnp.cos(th)
    er = jnp.array([x[0]/r, x[1]/r, 0.]); ep = jnp.array([-x[1]/r, x[0]/r, 0.]); ez = jnp.array([0., 0., 1.])
    e1 = s*er+c*ez; e3 = -c*er+s*ez
    return jnp.stack([d@e1+rho_g*c, d@ep, d@e3+rho_g*s])
divc = jax.jit(jax.vmap(div_cart_point))
path, N, M, K, out1, out2 = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5], sys.argv[6]
a = np.fromfile(path, dtype='<f8')
r = jnp.asarray(a[:N]); z = jnp.asarray(a[N:2*N]); phi = jnp.asarray(a[2*N:2*N+M])
out = sfs(r, z).block_until_ready()
t1 = float('inf')
for _ in range(2):
    t = time.perf_counter(); out = sfs(r, z).block_until_ready(); t1 = min(t1, time.perf_counter()-t)
np.asarray(out[:K], dtype='<f8').tofile(out1)
X = jnp.stack([r[:M]*jnp.cos(phi), r[:M]*jnp.sin(phi), z[:M]], axis=1)
dc = divc(X).block_until_ready()
t2 = float('inf')
for _ in range(2):
    t = time.perf_counter(); dc = divc(X).block_until_ready(); t2 = min(t2, time.perf_counter()-t)
np.asarray(dc[:K], dtype='<f8').tofile(out2)
print(json.dumps({"peer": "jax", "version": jax.__version__, "w1_points_per_s": N/t1, "w2_points_per_s": M/t2,
                  "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss*1024}))
