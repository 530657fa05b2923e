//! Closest points of two line segments, the core of spherocylinder contact.
//!
//! A segment is written as `c + s e`, `s in [-h, h]`, with `e` a unit vector
//! and `h >= 0` its half length (`h = 0` is a point, i.e. a sphere). The
//! routine minimises `|(c1 + s e1) - (c2 + t e2)|^2` over the rectangle
//! `[-h1, h1] x [-h2, h2]` exactly:
//!
//! 1. zero-length segments reduce to point-segment projection;
//! 2. (nearly) parallel segments (`1 - (e1.e2)^2 < PARALLEL_EPS`) whose
//!    projections overlap take the **midpoint of the overlap interval** (the
//!    distance is constant along it, and an end point would create a spurious
//!    torque); disjoint ones take the nearest end;
//! 3. otherwise the unconstrained minimum is clamped to `s`, `t` is computed
//!    from it and clamped, and `s` recomputed from the clamped `t` (exact for
//!    this convex quadratic on a rectangle).

use crate::lanes::{map, max1, min1, F4, M4, V4};
use glam::DVec3;

/// Below this value of `1 - (e1.e2)^2` (angle ~1e-4 rad) segments are
/// treated as parallel. The distance error of the midpoint rule is then at
/// most `1e-4` times the overlap length.
pub const PARALLEL_EPS: f64 = 1e-8;

/// Parameters of the closest points: `p1 = c1 + s e1`, `p2 = c2 + t e2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoints {
    pub s: f64,
    pub t: f64,
}

#[inline]
fn clamp(x: f64, h: f64) -> f64 {
    min1(max1(x, -h), h)
}

/// Closest points of segment 1 (`c1`, unit `e1`, half length `h1`) and
/// segment 2, given `r = c1 - c2` (already the periodic minimum image).
#[inline]
pub fn closest_points(r: DVec3, e1: DVec3, h1: f64, e2: DVec3, h2: f64) -> ClosestPoints {
    // f(s,t) = |r + s e1 - t e2|^2
    let b = e1.dot(e2);
    let d = e1.dot(r);
    let e = e2.dot(r);
    if h1 == 0.0 {
        return ClosestPoints {
            s: 0.0,
            t: clamp(e, h2),
        };
    }
    if h2 == 0.0 {
        return ClosestPoints {
            s: clamp(-d, h1),
            t: 0.0,
        };
    }
    let denom = 1.0 - b * b;
    if denom < PARALLEL_EPS {
        // Segment 2 covers s in [-d - h2, -d + h2] on the axis of segment 1.
        let lo = max1(-d - h2, -h1);
        let hi = min1(-d + h2, h1);
        let s = if lo <= hi {
            0.5 * (lo + hi)
        } else if -d > 0.0 {
            h1
        } else {
            -h1
        };
        return ClosestPoints {
            s,
            t: clamp(e + b * s, h2),
        };
    }
    let s = clamp((b * e - d) / denom, h1);
    let t = e + b * s;
    if t < -h2 {
        ClosestPoints {
            s: clamp(-h2 * b - d, h1),
            t: -h2,
        }
    } else if t > h2 {
        ClosestPoints {
            s: clamp(h2 * b - d, h1),
            t: h2,
        }
    } else {
        ClosestPoints { s, t }
    }
}

/// [`closest_points`] of four segment pairs, branch-free: every case of
/// the scalar routine is computed in lanes and the scalar's choice selected
/// per lane, so each lane gives the scalar's bits. Returns `(s, t)`.
#[inline(always)]
pub fn closest_points4(r: V4, e1: V4, h1: F4, e2: V4, h2: F4) -> (F4, F4) {
    let zero = F4::splat(0.0);
    let clamp4 = |x: F4, h: F4| x.max(-h).min(h);
    let b = e1.dot(e2);
    let d = e1.dot(r);
    let e = e2.dot(r);
    let denom = 1.0 - b * b;
    // (Nearly) parallel: the midpoint of the overlap of the projections.
    let lo = (-d - h2).max(-h1);
    let hi = (-d + h2).min(h1);
    let s_par = lo
        .le(hi)
        .select(0.5 * (lo + hi), (-d).gt(zero).select(h1, -h1));
    let t_par = clamp4(e + b * s_par, h2);
    // General: clamp s, then t, then s again from the clamped t.
    let s_free = clamp4((b * e - d) / denom, h1);
    let t_free = e + b * s_free;
    let below = t_free.lt(-h2);
    let above = t_free.gt(h2);
    let s_gen = below.select(
        clamp4(-h2 * b - d, h1),
        above.select(clamp4(h2 * b - d, h1), s_free),
    );
    let t_gen = below.select(-h2, above.select(h2, t_free));
    let parallel = denom.lt(F4::splat(PARALLEL_EPS));
    let (point1, point2) = (map(h1.0, |h| h == 0.0), map(h2.0, |h| h == 0.0));
    let (point1, point2) = (M4::from(point1), M4::from(point2));
    let s = point1.select(
        zero,
        point2.select(clamp4(-d, h1), parallel.select(s_par, s_gen)),
    );
    let t = point1.select(
        clamp4(e, h2),
        point2.select(zero, parallel.select(t_par, t_gen)),
    );
    (s, t)
}

impl ClosestPoints {
    /// The vector `p1 - p2` between the closest points.
    #[inline]
    pub fn separation(&self, r: DVec3, e1: DVec3, e2: DVec3) -> DVec3 {
        r + self.s * e1 - self.t * e2
    }
}

/// The contact normal of two spherocylinders from the separation `sep`
/// of their closest points (pointing from 2 to 1) and the sum of their
/// radii `reach`, with the distance `|sep|`: the rule the force kernel
/// applies lane by lane. Where the axes intersect (`|sep|` at most `1e-12`
/// of `reach`) the direction of `sep` is noise, and the normal is
/// [`degenerate_normal`] instead.
#[inline]
pub fn contact_normal(sep: DVec3, reach: f64, e1: DVec3, e2: DVec3) -> (DVec3, f64) {
    let dist = sep.length_squared().sqrt();
    if dist > 1e-12 * reach {
        (sep / dist, dist)
    } else {
        (degenerate_normal(e1, e2), dist)
    }
}

/// The normal of a pair whose axes intersect (distance ~0): any direction
/// normal to both axes.
pub fn degenerate_normal(e1: DVec3, e2: DVec3) -> DVec3 {
    let c = e1.cross(e2);
    if c.length_squared() > 1e-24 {
        c.normalize()
    } else {
        e1.any_orthonormal_vector()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn the_normal_of_intersecting_axes_is_normal_to_both() {
        let (e1, e2) = (DVec3::X, DVec3::Y);
        let (n, d) = contact_normal(DVec3::ZERO, 1.0, e1, e2);
        assert_eq!(d, 0.0);
        assert!((n.length() - 1.0).abs() < 1e-15 && n.dot(e1) == 0.0 && n.dot(e2) == 0.0);
        // Parallel axes through each other: still a unit normal to the axis.
        let (n, _) = contact_normal(DVec3::ZERO, 1.0, e1, e1);
        assert!((n.length() - 1.0).abs() < 1e-15 && n.dot(e1).abs() < 1e-15);
        let sep = DVec3::new(0.0, 0.3, 0.4);
        assert_eq!(contact_normal(sep, 1.0, e1, e2), (sep / 0.5, 0.5));
    }

    proptest! {
        #[test]
        fn four_lanes_give_the_scalar_bits(
            v in proptest::collection::vec(-2.0f64..2.0, 40),
            kinds in proptest::collection::vec(0u8..5, 4),
        ) {
            let unit = |k: usize| DVec3::new(v[k], v[k + 1], v[k + 2]).normalize_or(DVec3::Z);
            let mut args = Vec::new();
            for lane in 0..4 {
                let o = 10 * lane;
                let r = DVec3::new(v[o], v[o + 1], v[o + 2]);
                let e1 = unit(o + 3);
                // Points, parallel and nearly parallel axes, general pairs.
                let e2 = match kinds[lane] {
                    1 => e1,
                    2 => (e1 + 1e-6 * unit(o + 6)).normalize(),
                    _ => unit(o + 6),
                };
                let h1 = if kinds[lane] == 3 { 0.0 } else { v[o + 9].abs() };
                let h2 = if kinds[lane] == 4 { 0.0 } else { v[(o + 13) % 40].abs() };
                args.push((r, e1, h1, e2, h2));
            }
            let (s, t) = closest_points4(
                V4::from_fn(|k| args[k].0),
                V4::from_fn(|k| args[k].1),
                F4::from_fn(|k| args[k].2),
                V4::from_fn(|k| args[k].3),
                F4::from_fn(|k| args[k].4),
            );
            for (k, &(r, e1, h1, e2, h2)) in args.iter().enumerate() {
                let c = closest_points(r, e1, h1, e2, h2);
                prop_assert_eq!(s.0[k].to_bits(), c.s.to_bits());
                prop_assert_eq!(t.0[k].to_bits(), c.t.to_bits());
            }
        }
    }

    fn dist(r: DVec3, e1: DVec3, h1: f64, e2: DVec3, h2: f64) -> f64 {
        closest_points(r, e1, h1, e2, h2)
            .separation(r, e1, e2)
            .length()
    }

    /// Minimum over a fine grid, refined around the best cell: an upper
    /// bound that converges to the true minimum.
    fn brute(r: DVec3, e1: DVec3, h1: f64, e2: DVec3, h2: f64) -> f64 {
        let f = |s: f64, t: f64| (r + s * e1 - t * e2).length();
        let n = 200;
        let (mut bs, mut bt, mut best) = (0.0, 0.0, f64::INFINITY);
        for a in 0..=n {
            for c in 0..=n {
                let s = -h1 + 2.0 * h1 * a as f64 / n as f64;
                let t = -h2 + 2.0 * h2 * c as f64 / n as f64;
                let v = f(s, t);
                if v < best {
                    (bs, bt, best) = (s, t, v);
                }
            }
        }
        let (ws, wt) = (2.0 * h1 / n as f64, 2.0 * h2 / n as f64);
        for a in 0..=n {
            for c in 0..=n {
                let s = clamp(bs - ws + 2.0 * ws * a as f64 / n as f64, h1);
                let t = clamp(bt - wt + 2.0 * wt * c as f64 / n as f64, h2);
                best = best.min(f(s, t));
            }
        }
        best
    }

    #[test]
    fn crossing_segments() {
        let r = DVec3::new(0.0, 0.0, 1.0);
        let c = closest_points(r, DVec3::X, 1.0, DVec3::Y, 1.0);
        assert_eq!((c.s, c.t), (0.0, 0.0));
        assert!((dist(r, DVec3::X, 1.0, DVec3::Y, 1.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn parallel_overlapping_takes_midpoint() {
        // Segment 2 is shifted by 0.5 along x and 1 in y: overlap is s in [-0.5, 1].
        let r = DVec3::new(-0.5, 1.0, 0.0);
        let c = closest_points(r, DVec3::X, 1.0, DVec3::X, 1.0);
        assert!((c.s - 0.25).abs() < 1e-15, "{c:?}");
        assert!((c.t - (-0.25)).abs() < 1e-15, "{c:?}");
        // Antiparallel: same answer for s.
        let c = closest_points(r, DVec3::X, 1.0, -DVec3::X, 1.0);
        assert!((c.s - 0.25).abs() < 1e-15, "{c:?}");
        assert!((c.t - 0.25).abs() < 1e-15, "{c:?}");
    }

    #[test]
    fn parallel_end_to_end() {
        let r = DVec3::new(3.0, 0.0, 0.0); // segment 1 to the right of 2
        let c = closest_points(r, DVec3::X, 1.0, DVec3::X, 1.0);
        assert_eq!((c.s, c.t), (-1.0, 1.0));
        assert!((dist(r, DVec3::X, 1.0, DVec3::X, 1.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn zero_length_segments() {
        let r = DVec3::new(0.3, 0.4, 0.0);
        assert!((dist(r, DVec3::X, 0.0, DVec3::Y, 0.0) - 0.5).abs() < 1e-15);
        // Point above the middle of a segment.
        let c = closest_points(DVec3::new(0.2, 1.0, 0.0), DVec3::Z, 0.0, DVec3::X, 1.0);
        assert_eq!((c.s, c.t), (0.0, 0.2));
        // Point beyond the end of a segment.
        let c = closest_points(DVec3::new(-2.0, 1.0, 0.0), DVec3::Z, 0.0, DVec3::X, 1.0);
        assert_eq!(c.t, -1.0);
        let c = closest_points(DVec3::new(0.0, 0.0, 5.0), DVec3::Z, 1.0, DVec3::X, 0.0);
        assert_eq!(c.s, -1.0);
    }

    #[test]
    fn t_shape_and_l_shape() {
        // End of segment 2 touching the middle of segment 1 (T shape).
        let r = DVec3::new(0.0, -2.0, 0.0);
        let c = closest_points(r, DVec3::X, 1.0, DVec3::Y, 1.0);
        assert!((c.s).abs() < 1e-15 && (c.t + 1.0).abs() < 1e-15, "{c:?}");
        // L shape: both at ends.
        let r = DVec3::new(2.0, -2.0, 0.0);
        let c = closest_points(r, DVec3::X, 1.0, DVec3::Y, 1.0);
        assert!(
            (c.s + 1.0).abs() < 1e-15 && (c.t + 1.0).abs() < 1e-15,
            "{c:?}"
        );
    }

    fn unit() -> impl Strategy<Value = DVec3> {
        (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
            .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 1e-4)
            .prop_map(|(x, y, z)| DVec3::new(x, y, z).normalize())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        #[test]
        fn matches_brute_force(
            r in (-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0).prop_map(|(x, y, z)| DVec3::new(x, y, z)),
            e1 in unit(), e2 in unit(),
            h1 in prop_oneof![Just(0.0), 0.0f64..2.5], h2 in prop_oneof![Just(0.0), 0.0f64..2.5],
            parallel in prop_oneof![Just(0u8), Just(1), Just(2)],
        ) {
            // A third of the cases are exactly parallel or antiparallel.
            let e2 = match parallel { 1 => e1, 2 => -e1, _ => e2 };
            let c = closest_points(r, e1, h1, e2, h2);
            prop_assert!(c.s.abs() <= h1 && c.t.abs() <= h2);
            let d = dist(r, e1, h1, e2, h2);
            let b = brute(r, e1, h1, e2, h2);
            // The exact answer is never above the sampled minimum, and the
            // sampled minimum converges to it (grid error ~ (h/n^2)).
            prop_assert!(d <= b + 1e-12, "d={d} brute={b}");
            prop_assert!(b - d < 1e-3, "d={d} brute={b}");
            // Symmetry: swapping the segments gives the same distance.
            let d2 = dist(-r, e2, h2, e1, h1);
            prop_assert!((d - d2).abs() < 1e-12, "d={d} swapped={d2}");
        }
    }
}
