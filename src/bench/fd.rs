//! Central finite differences on the value of omega: the method the AD path
//! replaces, for the benchmark's accuracy-against-step study.

use crate::model::field::ScalarField;
use crate::studies::demo::DemoScene;

/// The six W1 outputs from central differences of omega with step `h`
/// (first derivatives by two-point, second by three- and four-point stencils);
/// None where the difference quotients give no direction (grad omega = 0 in f64).
pub fn w1_point(s: &DemoScene, nu: f64, h: f64, r: f64, z: f64) -> Option<[f64; 6]> {
    let om = s.omega();
    let w = |a: f64, b: f64| om.value(a, b);
    let w0 = w(r, z);
    let (wrp, wrm, wzp, wzm) = (w(r + h, z), w(r - h, z), w(r, z + h), w(r, z - h));
    let wr = (wrp - wrm) / (2.0 * h);
    let wz = (wzp - wzm) / (2.0 * h);
    let wrr = (wrp - 2.0 * w0 + wrm) / (h * h);
    let wzz = (wzp - 2.0 * w0 + wzm) / (h * h);
    let wrz =
        (w(r + h, z + h) - w(r + h, z - h) - w(r - h, z + h) + w(r - h, z - h)) / (4.0 * h * h);
    let n2 = wr * wr + wz * wz;
    if !(n2 > 0.0 && n2.is_finite()) {
        return None;
    }
    // theta = atan2(y, x), y = w_z, x = -w_r; d theta = (x dy - y dx)/(x^2 + y^2).
    let theta = wz.atan2(-wr);
    let th_r = (-wr * wrz + wz * wrr) / n2;
    let th_z = (-wr * wzz + wz * wrz) / n2;
    let (sn, cs) = theta.sin_cos();
    let k1 = sn * th_r + cs * th_z;
    let k3 = -cs * th_r + sn * th_z;
    let rg = s.rho_g;
    let p = rg * (s.height - z);
    let pp = nu * p;
    let tau = s.mu * p;
    let r1 = -nu * rg * cs + (p - pp) * (k3 - sn / r) + rg * cs;
    let r2 = -s.mu * rg * sn + (k1 - 2.0 * cs / r) * tau;
    let r3 = -rg * sn + (p - pp) * k1 + rg * sn;
    let out = [theta, k1, k3, r1, r2, r3];
    out.iter().all(|v| v.is_finite()).then_some(out)
}
