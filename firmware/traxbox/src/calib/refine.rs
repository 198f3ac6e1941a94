//! Levenberg-Marquardt refinement: the lens parameters and every view's pose with their
//! matched corners in; the parameters that minimise the reprojection error, and their
//! standard errors, out.

use super::lens::{Lens, SheetPose};
use nalgebra::{DMatrix, DVector, Vector3};

/// A view during the fit: its `(sheet mm, pixel)` corners, which of them are still used,
/// and its current pose.
#[derive(Clone)]
pub(super) struct Work {
    pub(super) pts: Vec<([f64; 2], [f64; 2])>,
    pub(super) active: Vec<bool>,
    pub(super) pose: SheetPose,
}

/// The refined fit: the lens parameters (in [`Lens`]'s array order fx, fy, cx, cy, k1, k2,
/// p1, p2, k3), the views with their final poses, the parameters left free, and whether k3
/// was one of them.
pub(super) struct Refined {
    pub(super) k: [f64; 9],
    pub(super) work: Vec<Work>,
    pub(super) free: Vec<usize>,
    pub(super) k3_free: bool,
}

/// Refines `init` and the views' poses: focal lengths, principal point and k1 first, then
/// k2, p1, p2 as well, so that the distortion starts from a sensible focal length; drops
/// outlying corners once and refits; frees k3 only when the views show it.
pub(super) fn refine(init: &Lens, mut work: Vec<Work>) -> Refined {
    let mut k = init.to_array();
    let stages: [&[usize]; 2] = [&[0, 1, 2, 3, 4], &[0, 1, 2, 3, 4, 5, 6, 7]];
    for free in stages {
        lm(&mut k, &mut work, free, 60);
    }
    drop_outliers(&k, &mut work);
    let free8: &[usize] = &[0, 1, 2, 3, 4, 5, 6, 7];
    let cost8 = lm(&mut k, &mut work, free8, 100);
    // k3 only when the views show it: significant, and a clear gain in the fit.
    let mut k_try = k;
    let mut work_try = work.clone();
    let free9: &[usize] = &[0, 1, 2, 3, 4, 5, 6, 7, 8];
    let cost9 = lm(&mut k_try, &mut work_try, free9, 100);
    let se9 = std_errors(&k_try, &work_try, free9);
    let k3_free = cost9 < 0.98 * cost8 && k_try[8].abs() > 3.0 * se9[8] && se9[8].is_finite();
    if k3_free {
        Refined {
            k: k_try,
            work: work_try,
            free: free9.to_vec(),
            k3_free,
        }
    } else {
        Refined {
            k,
            work,
            free: free8.to_vec(),
            k3_free,
        }
    }
}

/// Stops using the corners more than 4 RMS (and 1 px) off their projection through `k`: a
/// misread corner or a wrong match.
fn drop_outliers(k: &[f64; 9], work: &mut [Work]) {
    let (sse0, n0) = residual_stats(k, work);
    let rms0 = (sse0 / n0.max(1) as f64).sqrt();
    let limit = (4.0 * rms0).max(1.0);
    let lens = Lens::from_array(k);
    for wv in work {
        let r = wv.pose.rotation();
        let t = Vector3::from(wv.pose.t);
        for (p, a) in wv.pts.iter().zip(wv.active.iter_mut()) {
            let q = lens.project(r * Vector3::new(p.0[0], p.0[1], 0.0) + t);
            if (q[0] - p.1[0]).hypot(q[1] - p.1[1]) > limit {
                *a = false;
            }
        }
    }
}

/// Sum of squared residuals and the number of corners used.
pub(super) fn residual_stats(k: &[f64; 9], work: &[Work]) -> (f64, usize) {
    let lens = Lens::from_array(k);
    let (mut s, mut n) = (0.0, 0);
    for wv in work {
        let r = wv.pose.rotation();
        let t = Vector3::from(wv.pose.t);
        for (p, &a) in wv.pts.iter().zip(&wv.active) {
            if a {
                let q = lens.project(r * Vector3::new(p.0[0], p.0[1], 0.0) + t);
                s += (q[0] - p.1[0]).powi(2) + (q[1] - p.1[1]).powi(2);
                n += 1;
            }
        }
    }
    (s, n)
}

/// Residuals (projected minus observed) and Jacobians of one view: with respect to the 9 lens
/// parameters and to its 6 pose parameters, by central differences.
fn view_jacobian(k: &[f64; 9], wv: &Work) -> (Vec<f64>, Vec<[f64; 9]>, Vec<[f64; 6]>) {
    let pts: Vec<&([f64; 2], [f64; 2])> = wv
        .pts
        .iter()
        .zip(&wv.active)
        .filter(|(_, a)| **a)
        .map(|(p, _)| p)
        .collect();
    let project_all = |k: &[f64; 9], pose: &SheetPose| -> Vec<f64> {
        let lens = Lens::from_array(k);
        let r = pose.rotation();
        let t = Vector3::from(pose.t);
        let mut out = Vec::with_capacity(2 * pts.len());
        for p in &pts {
            let q = lens.project(r * Vector3::new(p.0[0], p.0[1], 0.0) + t);
            out.push(q[0]);
            out.push(q[1]);
        }
        out
    };
    let base = project_all(k, &wv.pose);
    let m = base.len();
    let mut res = Vec::with_capacity(m);
    for (i, p) in pts.iter().enumerate() {
        res.push(base[2 * i] - p.1[0]);
        res.push(base[2 * i + 1] - p.1[1]);
    }
    let mut jk = vec![[0.0; 9]; m];
    for j in 0..9 {
        let hstep = if j < 4 {
            1e-4 * k[j].abs().max(1.0)
        } else {
            1e-6
        };
        let (mut kp, mut km) = (*k, *k);
        kp[j] += hstep;
        km[j] -= hstep;
        let (a, b) = (project_all(&kp, &wv.pose), project_all(&km, &wv.pose));
        for (row, (a, b)) in jk.iter_mut().zip(a.iter().zip(&b)) {
            row[j] = (a - b) / (2.0 * hstep);
        }
    }
    let mut jp = vec![[0.0; 6]; m];
    for j in 0..6 {
        let hstep = if j < 3 {
            1e-6
        } else {
            1e-5 * wv.pose.t[j - 3].abs().max(1.0)
        };
        let (mut pp, mut pm) = (wv.pose, wv.pose);
        if j < 3 {
            pp.rvec[j] += hstep;
            pm.rvec[j] -= hstep;
        } else {
            pp.t[j - 3] += hstep;
            pm.t[j - 3] -= hstep;
        }
        let (a, b) = (project_all(k, &pp), project_all(k, &pm));
        for (row, (a, b)) in jp.iter_mut().zip(a.iter().zip(&b)) {
            row[j] = (a - b) / (2.0 * hstep);
        }
    }
    (res, jk, jp)
}

/// Normal equations `J^T J` and `J^T r` over the lens parameters in `free` and every pose.
fn normal_equations(
    k: &[f64; 9],
    work: &[Work],
    free: &[usize],
) -> (DMatrix<f64>, DVector<f64>, f64) {
    let nf = free.len();
    let n = nf + 6 * work.len();
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut g = DVector::<f64>::zeros(n);
    let mut cost = 0.0;
    for (v, wv) in work.iter().enumerate() {
        let (res, jk, jp) = view_jacobian(k, wv);
        let o = nf + 6 * v;
        for i in 0..res.len() {
            let mut row = [0.0; 15];
            for (c, &f) in free.iter().enumerate() {
                row[c] = jk[i][f];
            }
            row[nf..nf + 6].copy_from_slice(&jp[i]);
            let idx = |c: usize| if c < nf { c } else { o + c - nf };
            for c1 in 0..nf + 6 {
                if row[c1] == 0.0 {
                    continue;
                }
                g[idx(c1)] += row[c1] * res[i];
                for c2 in 0..nf + 6 {
                    a[(idx(c1), idx(c2))] += row[c1] * row[c2];
                }
            }
            cost += res[i] * res[i];
        }
    }
    (a, g, cost)
}

/// Levenberg-Marquardt on the reprojection error over the lens parameters in `free` (the
/// others held) and every view's pose; returns the final sum of squared residuals.
fn lm(k: &mut [f64; 9], work: &mut [Work], free: &[usize], iterations: usize) -> f64 {
    let nf = free.len();
    let mut lambda = 1e-3;
    let (mut a, mut g, mut cost) = normal_equations(k, work, free);
    for _ in 0..iterations {
        let mut aug = a.clone();
        for i in 0..aug.nrows() {
            aug[(i, i)] += lambda * a[(i, i)].max(1e-9);
        }
        let Some(ch) = aug.cholesky() else {
            lambda *= 10.0;
            continue;
        };
        let delta = ch.solve(&(-&g));
        let mut k_new = *k;
        for (c, &f) in free.iter().enumerate() {
            k_new[f] += delta[c];
        }
        let poses: Vec<SheetPose> = work
            .iter()
            .enumerate()
            .map(|(v, wv)| {
                let o = nf + 6 * v;
                SheetPose {
                    rvec: [
                        wv.pose.rvec[0] + delta[o],
                        wv.pose.rvec[1] + delta[o + 1],
                        wv.pose.rvec[2] + delta[o + 2],
                    ],
                    t: [
                        wv.pose.t[0] + delta[o + 3],
                        wv.pose.t[1] + delta[o + 4],
                        wv.pose.t[2] + delta[o + 5],
                    ],
                }
            })
            .collect();
        let old: Vec<SheetPose> = work.iter().map(|wv| wv.pose).collect();
        for (wv, p) in work.iter_mut().zip(&poses) {
            wv.pose = *p;
        }
        let (new_cost, _) = residual_stats(&k_new, work);
        if new_cost.is_finite() && new_cost < cost {
            let gain = (cost - new_cost) / cost.max(1e-30);
            *k = k_new;
            (a, g, cost) = normal_equations(k, work, free);
            lambda = (lambda / 3.0).max(1e-12);
            if gain < 1e-12 {
                break;
            }
        } else {
            for (wv, p) in work.iter_mut().zip(&old) {
                wv.pose = *p;
            }
            lambda *= 4.0;
            if lambda > 1e12 {
                break;
            }
        }
    }
    cost
}

/// Standard errors of the 9 lens parameters (0 for those not in `free`) from the fit's
/// covariance `s^2 (J^T J)^-1`, s^2 the residual variance.
pub(super) fn std_errors(k: &[f64; 9], work: &[Work], free: &[usize]) -> [f64; 9] {
    let (a, _, cost) = normal_equations(k, work, free);
    let (_, n) = residual_stats(k, work);
    let dof = (2 * n).saturating_sub(a.nrows()).max(1);
    let s2 = cost / dof as f64;
    let mut out = [0.0; 9];
    let Some(inv) = a.cholesky().map(|c| c.inverse()) else {
        return [f64::INFINITY; 9];
    };
    for (c, &f) in free.iter().enumerate() {
        out[f] = (s2 * inv[(c, c)]).max(0.0).sqrt();
    }
    out
}
