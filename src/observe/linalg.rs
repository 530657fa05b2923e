//! Small dense linear algebra for the observers: symmetric 3x3
//! eigensystems (cyclic Jacobi) and 3x3 inverses.

use glam::DVec3;

pub type Mat3 = [[f64; 3]; 3];

/// Eigenvalues (descending) and unit eigenvectors of a symmetric matrix.
pub fn symmetric_eigen(m: &Mat3) -> ([f64; 3], [DVec3; 3]) {
    let mut a = *m;
    let mut v: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..50 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let scale = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2) + off;
        if off <= 1e-30 * scale.max(1e-300) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let values = order.map(|i| a[i][i]);
    let vectors = order.map(|i| DVec3::new(v[0][i], v[1][i], v[2][i]));
    (values, vectors)
}

/// Inverse of a 3x3 matrix, `None` if (nearly) singular.
pub fn inverse(m: &Mat3) -> Option<Mat3> {
    let c = |r: usize, s: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (s1, s2) = ((s + 1) % 3, (s + 2) % 3);
        m[r1][s1] * m[r2][s2] - m[r1][s2] * m[r2][s1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let norm: f64 = m.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
    if !(det.abs() > 1e-12 * norm.powi(3)) {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for (r, row) in inv.iter_mut().enumerate() {
        for (s, x) in row.iter_mut().enumerate() {
            *x = c(s, r) / det;
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_of_a_rotated_diagonal_matrix() {
        let q = glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1);
        let axes = [q * DVec3::X, q * DVec3::Y, q * DVec3::Z];
        let lambda = [0.5, 2.0, -1.0];
        let mut m = [[0.0; 3]; 3];
        for (e, l) in axes.iter().zip(lambda) {
            let e = e.to_array();
            for a in 0..3 {
                for b in 0..3 {
                    m[a][b] += l * e[a] * e[b];
                }
            }
        }
        let (values, vectors) = symmetric_eigen(&m);
        assert!((values[0] - 2.0).abs() < 1e-12);
        assert!((values[1] - 0.5).abs() < 1e-12);
        assert!((values[2] + 1.0).abs() < 1e-12);
        assert!(vectors[0].dot(axes[1]).abs() > 1.0 - 1e-12);
        assert!(vectors[2].dot(axes[2]).abs() > 1.0 - 1e-12);
    }

    #[test]
    fn inverse_times_matrix_is_identity() {
        let m = [[2.0, 1.0, 0.5], [0.3, 3.0, -1.0], [0.0, 0.7, 1.5]];
        let inv = inverse(&m).unwrap();
        for a in 0..3 {
            for b in 0..3 {
                let p: f64 = (0..3).map(|k| m[a][k] * inv[k][b]).sum();
                assert!((p - (a == b) as u8 as f64).abs() < 1e-12);
            }
        }
        assert!(inverse(&[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]]).is_none());
    }
}
