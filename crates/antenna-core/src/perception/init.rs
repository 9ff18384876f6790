//! Where each class's fit starts: from the contacted points' spread and the beams' directions.
//! A fit that has run before starts from its own last solution instead ([`super::Recognizer`]).

use super::fit::{Fit, TapGeometry, residuals};
use super::shapes::{MAX_PARAMETERS, Shape, ShapeClass, frame_with_z};
use nalgebra::{Matrix3, Vector3};

/// The radius a fit starts from when the taps see one side only (m).
const DEFAULT_RADIUS_M: f64 = 0.03;

/// The taps' points, their centroid, and the half angle the beams' directions span about it.
fn spread(taps: &[TapGeometry]) -> (Vector3<f64>, f64) {
    let n = taps.len().max(1) as f64;
    let centroid = taps.iter().map(|t| t.point()).sum::<Vector3<f64>>() / n;
    let axis = centroid.normalize();
    let half = taps
        .iter()
        .map(|t| Vector3::from(t.direction).angle(&axis))
        .fold(0.0, f64::max);
    (centroid, half)
}

/// The points' covariance eigen-directions, least first, with their variances.
fn principal(taps: &[TapGeometry], centroid: &Vector3<f64>) -> ([Vector3<f64>; 3], [f64; 3]) {
    let mut c = Matrix3::zeros();
    for t in taps {
        let d = t.point() - centroid;
        c += d * d.transpose();
    }
    let e = c.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
    (
        order.map(|i| e.eigenvectors.column(i).into_owned()),
        order.map(|i| e.eigenvalues[i]),
    )
}

/// The start of `class`'s fit (`turn_rad` turns a box's section about its axis).
pub fn initial_shape(
    class: ShapeClass,
    taps: &[TapGeometry],
    cylinder: Option<&Fit>,
    turn_rad: f64,
    length_m: f64,
) -> Shape {
    let (centroid, half) = spread(taps);
    let toward = Vector3::new(centroid.x, centroid.y, 0.0)
        .try_normalize(1e-9)
        .unwrap_or(Vector3::x());
    let radius = if half > 1e-3 {
        (centroid.norm() * half.sin()).clamp(0.01, 0.15)
    } else {
        DEFAULT_RADIUS_M
    };
    let mut parameters = [0.0; MAX_PARAMETERS];
    let (axes, variances) = principal(taps, &centroid);
    // A standing object unless the points spread along one line far more than across it.
    let axis = if variances[2] > 16.0 * variances[1].max(1e-12) && axes[2].z.abs() > 0.5 {
        axes[2] * axes[2].z.signum()
    } else {
        Vector3::z()
    };
    match class {
        ShapeClass::Plane => {
            let planar = variances[1] > 4.0 * variances[0].max(1e-12);
            let mut n = if planar {
                axes[0]
            } else {
                -centroid.normalize()
            };
            if n.dot(&centroid) > 0.0 {
                n = -n;
            }
            parameters[2] = n.dot(&centroid);
            Shape {
                class,
                frame: frame_with_z(&n, &Vector3::x()),
                origin: Vector3::zeros(),
                parameters,
            }
        }
        ShapeClass::Sphere => {
            let c = centroid + radius * centroid.normalize();
            parameters[..3].copy_from_slice(c.as_slice());
            parameters[3] = radius;
            Shape {
                class,
                frame: Matrix3::identity(),
                origin: Vector3::zeros(),
                parameters,
            }
        }
        ShapeClass::Cylinder | ShapeClass::Box => {
            let frame = frame_with_z(&axis, &toward);
            let centre = centroid + radius * toward;
            if class == ShapeClass::Cylinder {
                parameters[4] = radius;
            } else {
                parameters[4] = turn_rad;
                parameters[5] = 0.8 * radius;
                parameters[6] = 0.8 * radius;
            }
            Shape {
                class,
                frame,
                origin: centre,
                parameters,
            }
        }
        ShapeClass::SlottedCylinder => {
            let base = cylinder
                .map(|f| f.shape.recentred())
                .unwrap_or_else(|| initial_shape(ShapeClass::Cylinder, taps, None, 0.0, length_m));
            let mut s = Shape { class, ..base };
            let r = base.parameters[4];
            // The taps the cylinder cannot explain by going deeper: the beam passed inside it.
            let a = base.direction();
            let axis_point = base.origin
                + base.parameters[2] * base.frame.column(0)
                + base.parameters[3] * base.frame.column(1);
            let (mut lo, mut hi, mut depth, mut count) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0);
            for t in taps {
                let [gap, _] = residuals(&base, t, length_m);
                if gap * t.lateral_std_m < -2.0 * t.lateral_std_m.max(0.001) {
                    let h = (t.point() - axis_point).dot(&a);
                    lo = lo.min(h);
                    hi = hi.max(h);
                    depth += -gap * t.lateral_std_m;
                    count += 1;
                }
            }
            let (centre, half, d) = if count > 0 {
                (
                    0.5 * (lo + hi),
                    0.5 * (hi - lo) + 0.003,
                    depth / count as f64,
                )
            } else {
                let h = (centroid - axis_point).dot(&a);
                (h, 0.002, 0.001)
            };
            s.parameters[4] = r;
            s.parameters[5] = centre;
            s.parameters[6] = half;
            s.parameters[7] = d.min(0.8 * r);
            s
        }
    }
}
