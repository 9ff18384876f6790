//! Rigid objects as signed distance functions with their outward normals.
//!
//! Distances are exact for the plane, the cylinder and the box; the slotted cylinder is the
//! cylinder minus a groove (a CSG difference), exact outside the groove's corners and a lower
//! bound near them, which is all that penalty contact needs.

use antenna_core::config::ObjectConfig;
use nalgebra::{Matrix3, Vector3};

/// Distance to an object's surface (negative inside) and the outward unit normal there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceDistance {
    pub distance: f64,
    pub normal: Vector3<f64>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Object {
    Plane {
        point: Vector3<f64>,
        normal: Vector3<f64>,
    },
    Cylinder(Cylinder),
    SlottedCylinder {
        cylinder: Cylinder,
        slot_bottom: f64,
        slot_top: f64,
        slot_radius: f64,
    },
    Box {
        center: Vector3<f64>,
        half: Vector3<f64>,
        to_world: Matrix3<f64>,
    },
    Sphere {
        center: Vector3<f64>,
        radius: f64,
    },
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cylinder {
    pub base: Vector3<f64>,
    pub axis: Vector3<f64>,
    pub radius: f64,
    pub length: f64,
}

impl Object {
    /// Build from a validated configuration entry.
    pub fn from_config(c: &ObjectConfig) -> Self {
        let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
        match c {
            ObjectConfig::Plane { point_m, normal } => Object::Plane {
                point: v(point_m),
                normal: v(normal).normalize(),
            },
            ObjectConfig::Cylinder {
                base_m,
                axis,
                radius_m,
                length_m,
            } => Object::Cylinder(Cylinder {
                base: v(base_m),
                axis: v(axis).normalize(),
                radius: *radius_m,
                length: *length_m,
            }),
            ObjectConfig::SlottedCylinder {
                base_m,
                axis,
                radius_m,
                length_m,
                slot_bottom_m,
                slot_top_m,
                slot_depth_m,
            } => Object::SlottedCylinder {
                cylinder: Cylinder {
                    base: v(base_m),
                    axis: v(axis).normalize(),
                    radius: *radius_m,
                    length: *length_m,
                },
                slot_bottom: *slot_bottom_m,
                slot_top: *slot_top_m,
                slot_radius: radius_m - slot_depth_m,
            },
            ObjectConfig::Sphere { center_m, radius_m } => Object::Sphere {
                center: v(center_m),
                radius: *radius_m,
            },
            ObjectConfig::Box {
                center_m,
                half_extents_m,
                yaw_rad,
                pitch_rad,
            } => {
                let yaw = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), *yaw_rad);
                let pitch = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), *pitch_rad);
                Object::Box {
                    center: v(center_m),
                    half: v(half_extents_m),
                    to_world: (yaw * pitch).into_inner(),
                }
            }
        }
    }

    pub fn distance(&self, p: &Vector3<f64>) -> SurfaceDistance {
        match self {
            Object::Plane { point, normal } => SurfaceDistance {
                distance: (p - point).dot(normal),
                normal: *normal,
            },
            Object::Cylinder(c) => c.distance(p),
            Object::SlottedCylinder {
                cylinder,
                slot_bottom,
                slot_top,
                slot_radius,
            } => {
                let solid = cylinder.distance(p);
                // The groove: radius >= slot_radius and height within the slot (a 2D box in (r, h)).
                let (r, h, radial) = cylinder.local(p);
                let centre = 0.5 * (slot_bottom + slot_top);
                let half = 0.5 * (slot_top - slot_bottom);
                let (d, gr, gh) = box2d(slot_radius - r, h - centre, half);
                // Gradient of the groove's distance in (r, h): d/dr of (slot_radius - r) is -1.
                let groove = SurfaceDistance {
                    distance: d,
                    normal: -gr * radial + gh * cylinder.axis,
                };
                if -groove.distance > solid.distance {
                    SurfaceDistance {
                        distance: -groove.distance,
                        normal: -groove.normal,
                    }
                } else {
                    solid
                }
            }
            Object::Sphere { center, radius } => {
                let d = p - center;
                let r = d.norm();
                SurfaceDistance {
                    distance: r - radius,
                    normal: d.try_normalize(1e-15).unwrap_or(Vector3::z()),
                }
            }
            Object::Box {
                center,
                half,
                to_world,
            } => {
                let local = to_world.transpose() * (p - center);
                let q = local.abs() - half;
                let outside = q.map(|x| x.max(0.0));
                let (distance, grad_local) = if outside.norm() > 0.0 {
                    let n = outside.norm();
                    (n, outside.component_mul(&local.map(f64::signum)) / n)
                } else {
                    let axis = q.imax();
                    let mut g = Vector3::zeros();
                    g[axis] = local[axis].signum();
                    (q[axis], g)
                };
                SurfaceDistance {
                    distance,
                    normal: to_world * grad_local,
                }
            }
        }
    }
}

impl Cylinder {
    /// (radial distance, height along the axis, unit radial direction).
    fn local(&self, p: &Vector3<f64>) -> (f64, f64, Vector3<f64>) {
        let d = p - self.base;
        let h = d.dot(&self.axis);
        let radial = d - h * self.axis;
        let r = radial.norm();
        let unit = if r > 1e-15 {
            radial / r
        } else {
            self.axis
                .cross(&Vector3::x())
                .try_normalize(1e-12)
                .unwrap_or(Vector3::y())
        };
        (r, h, unit)
    }

    fn distance(&self, p: &Vector3<f64>) -> SurfaceDistance {
        let (r, h, radial) = self.local(p);
        let half = 0.5 * self.length;
        let (d, gr, gh) = box2d(r - self.radius, h - half, half);
        SurfaceDistance {
            distance: d,
            normal: gr * radial + gh * self.axis,
        }
    }
}

/// Signed distance in 2D to the region {u <= 0, |v| <= half} (a half-strip), with its gradient
/// (du, dv). `u` is already the signed offset from the region's edge along the first axis.
fn box2d(u: f64, v: f64, half: f64) -> (f64, f64, f64) {
    let qv = v.abs() - half;
    if u > 0.0 && qv > 0.0 {
        let n = u.hypot(qv);
        (n, u / n, qv / n * v.signum())
    } else if u > qv {
        (u, 1.0, 0.0)
    } else {
        (qv, 0.0, v.signum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_gradient(o: &Object, p: Vector3<f64>) {
        let s = o.distance(&p);
        let eps = 1e-7;
        for i in 0..3 {
            let mut dp = Vector3::zeros();
            dp[i] = eps;
            let fd =
                (o.distance(&(p + dp)).distance - o.distance(&(p - dp)).distance) / (2.0 * eps);
            assert!(
                (fd - s.normal[i]).abs() < 1e-5,
                "{o:?} at {p:?}: {fd} vs {}",
                s.normal[i]
            );
        }
        assert!((s.normal.norm() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn cylinder_distances_and_normals() {
        let c = Object::Cylinder(Cylinder {
            base: Vector3::new(0.5, 0.0, -0.1),
            axis: Vector3::z(),
            radius: 0.02,
            length: 0.3,
        });
        assert!((c.distance(&Vector3::new(0.45, 0.0, 0.0)).distance - 0.03).abs() < 1e-12);
        assert!((c.distance(&Vector3::new(0.5, 0.0, 0.0)).distance + 0.02).abs() < 1e-12);
        assert!((c.distance(&Vector3::new(0.5, 0.0, 0.25)).distance - 0.05).abs() < 1e-12);
        for p in [
            Vector3::new(0.45, 0.01, 0.0),
            Vector3::new(0.51, 0.0, 0.23),
            Vector3::new(0.46, 0.03, -0.15),
        ] {
            check_gradient(&c, p);
        }
    }

    #[test]
    fn slot_recedes_the_surface() {
        let o = Object::from_config(&ObjectConfig::SlottedCylinder {
            base_m: [0.5, 0.0, -0.05],
            axis: [0.0, 0.0, 1.0],
            radius_m: 0.03,
            length_m: 0.2,
            slot_bottom_m: 0.057,
            slot_top_m: 0.067,
            slot_depth_m: 0.01,
        });
        // Outside the slot the side is at x = 0.47; in the slot its floor is at 0.48.
        let z_slot = -0.05 + 0.062;
        assert!((o.distance(&Vector3::new(0.46, 0.0, 0.0)).distance - 0.01).abs() < 1e-12);
        assert!((o.distance(&Vector3::new(0.477, 0.0, z_slot)).distance - 0.003).abs() < 1e-12);
        // Between the slot's lips the solid is beyond the point: the distance is positive.
        assert!(o.distance(&Vector3::new(0.471, 0.0, z_slot)).distance > 0.0);
        assert!(o.distance(&Vector3::new(0.471, 0.0, 0.0)).distance < 0.0);
        check_gradient(&o, Vector3::new(0.477, 0.001, z_slot));
    }

    #[test]
    fn box_and_plane() {
        let b = Object::from_config(&ObjectConfig::Box {
            center_m: [1.0, 0.0, 0.0],
            half_extents_m: [0.1, 0.2, 0.3],
            yaw_rad: 0.3,
            pitch_rad: 0.0,
        });
        let to_world = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3);
        let p = Vector3::new(1.0, 0.0, 0.0) + to_world * Vector3::new(-0.15, 0.0, 0.0);
        assert!((b.distance(&p).distance - 0.05).abs() < 1e-12);
        check_gradient(&b, p + Vector3::new(0.0, 0.01, 0.02));
        let plane = Object::from_config(&ObjectConfig::Plane {
            point_m: [0.0, 0.1, 0.0],
            normal: [0.0, -2.0, 0.0],
        });
        assert!((plane.distance(&Vector3::zeros()).distance - 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_sphere_is_its_radius_away_from_its_centre() {
        let s = Object::from_config(&ObjectConfig::Sphere {
            center_m: [0.6, 0.1, 0.0],
            radius_m: 0.04,
        });
        assert!((s.distance(&Vector3::new(0.5, 0.1, 0.0)).distance - 0.06).abs() < 1e-12);
        assert!((s.distance(&Vector3::new(0.6, 0.1, 0.0)).distance + 0.04).abs() < 1e-12);
        check_gradient(&s, Vector3::new(0.55, 0.13, 0.02));
    }
}
