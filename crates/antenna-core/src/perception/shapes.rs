//! The shape primitives the recogniser fits taps to, as signed distance functions over a small
//! parameter vector, and the contact of a straight beam with them.
//!
//! A primitive with a direction (a plane's normal, the axis of a cylinder or a box) holds a
//! reference frame fixed during a fit; its first two parameters tilt the direction from the
//! frame's Z: `d = F (t0, t1, 1) / |(t0, t1, 1)|`. Near the solution the tilts are small, so the
//! fit's covariance is that of two angles (rad) and has no pole. Cylinders and boxes are taken
//! as infinite along their axis: from a fixed base the beam feels an object's side (its
//! silhouette), and the library's objects are taller than the band the exploration taps.

use nalgebra::{Matrix3, Vector3};

/// The most parameters a primitive has (the slotted cylinder's).
pub const MAX_PARAMETERS: usize = 8;

/// The classes, named as the configuration's object kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShapeClass {
    Plane,
    Sphere,
    Cylinder,
    Box,
    SlottedCylinder,
}

impl ShapeClass {
    pub const ALL: [ShapeClass; 5] = [
        ShapeClass::Plane,
        ShapeClass::Sphere,
        ShapeClass::Cylinder,
        ShapeClass::Box,
        ShapeClass::SlottedCylinder,
    ];
    pub fn name(self) -> &'static str {
        match self {
            ShapeClass::Plane => "plane",
            ShapeClass::Sphere => "sphere",
            ShapeClass::Cylinder => "cylinder",
            ShapeClass::Box => "box",
            ShapeClass::SlottedCylinder => "slotted_cylinder",
        }
    }
    /// Plane: 2 tilts and the offset; sphere: centre and radius; cylinder: 2 tilts, the axis's
    /// place (2) and the radius; box: 2 tilts, place (2), the turn about the axis and 2 half
    /// widths; slotted cylinder: the cylinder's 5, the slot's centre along the axis, its half
    /// width and its depth.
    pub fn parameter_count(self) -> usize {
        match self {
            ShapeClass::Plane => 3,
            ShapeClass::Sphere => 4,
            ShapeClass::Cylinder => 5,
            ShapeClass::Box => 7,
            ShapeClass::SlottedCylinder => 8,
        }
    }
    pub fn code(self) -> usize {
        self as usize
    }
    /// Whether the class has a direction (its first two parameters are tilts).
    pub fn is_directed(self) -> bool {
        self != ShapeClass::Sphere
    }
}

/// One primitive: its class, its reference frame and origin, and its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    pub class: ShapeClass,
    /// Columns X, Y, Z of the reference frame (Z: the direction at zero tilt).
    pub frame: Matrix3<f64>,
    /// The place parameters are offsets from here along the frame's X and Y (m).
    pub origin: Vector3<f64>,
    pub parameters: [f64; MAX_PARAMETERS],
}

impl Shape {
    /// The direction of a directed class (unit), the frame's Z tilted by the first two
    /// parameters.
    pub fn direction(&self) -> Vector3<f64> {
        let p = &self.parameters;
        (self.frame * Vector3::new(p[0], p[1], 1.0)).normalize()
    }

    /// The axis's point in the plane of the frame's X and Y through the origin.
    fn axis_point(&self) -> Vector3<f64> {
        let p = &self.parameters;
        self.origin + p[2] * self.frame.column(0) + p[3] * self.frame.column(1)
    }

    /// The same shape with its frame turned onto its direction and the tilts zeroed (the
    /// parameters' covariance is then that of small angles about the direction).
    pub fn recentred(&self) -> Shape {
        if !self.class.is_directed() {
            return *self;
        }
        let d = self.direction();
        let mut s = *self;
        let x0 = self.frame.column(0).into_owned();
        let x = (x0 - x0.dot(&d) * d)
            .try_normalize(1e-9)
            .unwrap_or_else(|| d.cross(&Vector3::x()).normalize());
        s.frame = Matrix3::from_columns(&[x, d.cross(&x), d]);
        s.parameters[0] = 0.0;
        s.parameters[1] = 0.0;
        if matches!(
            self.class,
            ShapeClass::Cylinder | ShapeClass::Box | ShapeClass::SlottedCylinder
        ) {
            // The same axis line, its point re-expressed in the new frame's X and Y.
            let c = self.axis_point();
            let along = (c - self.origin).dot(&d);
            let foot = c - along * d;
            let off = foot - self.origin;
            s.parameters[2] = off.dot(&s.frame.column(0));
            s.parameters[3] = off.dot(&s.frame.column(1));
            if self.class == ShapeClass::SlottedCylinder {
                s.parameters[5] -= along;
            }
        }
        s
    }

    /// Signed distance from `q` to the surface (m, negative inside).
    pub fn distance(&self, q: &Vector3<f64>) -> f64 {
        let p = &self.parameters;
        match self.class {
            ShapeClass::Plane => self.direction().dot(q) - p[2],
            ShapeClass::Sphere => (q - Vector3::new(p[0], p[1], p[2])).norm() - p[3],
            ShapeClass::Cylinder => self.radial(q).0 - p[4],
            ShapeClass::SlottedCylinder => {
                let (r, s) = self.radial(q);
                let solid = r - p[4];
                let groove = box2d(p[4] - p[7] - r, s - p[5], p[6].abs());
                solid.max(-groove)
            }
            ShapeClass::Box => {
                let (_, g1, g2) = self.box_axes();
                let d = q - self.axis_point();
                let u = d.dot(&g1).abs() - p[5].abs();
                let v = d.dot(&g2).abs() - p[6].abs();
                let outside = u.max(0.0).hypot(v.max(0.0));
                outside + u.max(v).min(0.0)
            }
        }
    }

    /// The distance from the axis and the height along it from the axis point (m).
    fn radial(&self, q: &Vector3<f64>) -> (f64, f64) {
        let a = self.direction();
        let d = q - self.axis_point();
        let s = d.dot(&a);
        ((d - s * a).norm(), s)
    }

    /// The outward unit normal at `q` (numerical gradient of the distance).
    pub fn normal(&self, q: &Vector3<f64>) -> Vector3<f64> {
        let h = 1e-6;
        let mut g = Vector3::zeros();
        for i in 0..3 {
            let mut e = Vector3::zeros();
            e[i] = h;
            g[i] = (self.distance(&(q + e)) - self.distance(&(q - e))) / (2.0 * h);
        }
        g.try_normalize(1e-12).unwrap_or(Vector3::z())
    }

    /// The same surface moved by `-by`: its distance at q is this one's at q + by.
    pub fn translated(&self, by: &Vector3<f64>) -> Shape {
        let mut s = *self;
        match self.class {
            ShapeClass::Plane => s.parameters[2] -= self.direction().dot(by),
            ShapeClass::Sphere => {
                for i in 0..3 {
                    s.parameters[i] -= by[i];
                }
            }
            _ => s.origin -= by,
        }
        s
    }

    /// [`Self::segment_contact`] for a beam whose line starts at `start` instead of the origin.
    pub fn segment_contact_from(
        &self,
        start: &Vector3<f64>,
        direction: &Vector3<f64>,
        length_m: f64,
    ) -> (f64, f64) {
        self.translated(start).segment_contact(direction, length_m)
    }

    /// Where a straight beam from the origin along the unit `direction`, `length_m` long, comes
    /// closest to the surface: (the smallest signed distance along it, the arc length there).
    /// A beam that touches the surface without entering it has a smallest distance of zero.
    pub fn segment_contact(&self, direction: &Vector3<f64>, length_m: f64) -> (f64, f64) {
        let p = &self.parameters;
        let at = |t: f64| self.distance(&(t * direction));
        match self.class {
            // Linear along the beam: the nearer end.
            ShapeClass::Plane => {
                let (d0, d1) = (at(0.0), at(length_m));
                if d1 <= d0 { (d1, length_m) } else { (d0, 0.0) }
            }
            ShapeClass::Sphere => {
                let c = Vector3::new(p[0], p[1], p[2]);
                let t = c.dot(direction).clamp(0.0, length_m);
                (at(t), t)
            }
            // The distance from a line is convex along the beam: its closest approach, exact.
            ShapeClass::Cylinder => {
                let t = self.line_closest(direction, length_m);
                (at(t), t)
            }
            // The prism's section against the beam's line: the separation along the line's
            // normal in the section (negative: how far the line must move to come clear, not how
            // deep its deepest point is, which a thin box would keep near zero), at the corner
            // that supports the section toward the line.
            ShapeClass::Box => self
                .box_line_contact(direction, length_m)
                .unwrap_or_else(|| golden_min(&at, 0.0, length_m)),
            // The groove makes it non-convex: the closest approaches to the outer and the floor's
            // cylinders, each refined around, and the better taken.
            ShapeClass::SlottedCylinder => {
                let t = self.line_closest(direction, length_m);
                let reach = 4.0 * (p[4].abs() + p[6].abs()) + 0.01;
                let a = golden_min(&at, (t - reach).max(0.0), (t + reach).min(length_m));
                let ends = [(at(0.0), 0.0), (at(length_m), length_m)];
                ends.into_iter()
                    .fold(a, |best, e| if e.0 < best.0 { e } else { best })
            }
        }
    }

    /// The box's section axes (unit, across the axis), turned by the fourth parameter.
    fn box_axes(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let a = self.direction();
        let x0 = self.frame.column(0).into_owned();
        let e1 = (x0 - x0.dot(&a) * a).normalize();
        let e2 = a.cross(&e1);
        let (s, c) = self.parameters[4].sin_cos();
        let g1 = c * e1 + s * e2;
        (a, g1, a.cross(&g1))
    }

    /// See [`Self::segment_contact`]'s box; None when the beam runs along the axis or its
    /// supporting corner lies beyond the beam's ends.
    fn box_line_contact(&self, direction: &Vector3<f64>, length_m: f64) -> Option<(f64, f64)> {
        let p = &self.parameters;
        let (a, g1, g2) = self.box_axes();
        let across = direction - direction.dot(&a) * a;
        let m = a.cross(&across).try_normalize(1e-9)?;
        let c = self.axis_point();
        // The line passes the centre at signed offset `offset` along m.
        let offset = -m.dot(&c);
        let side = offset.signum();
        let (s1, s2) = (m.dot(&g1).signum(), m.dot(&g2).signum());
        let support = p[5].abs() * m.dot(&g1).abs() + p[6].abs() * m.dot(&g2).abs();
        let corner = c + side * (s1 * p[5].abs() * g1 + s2 * p[6].abs() * g2);
        let t = closest_to_line(direction, &corner, &a)?;
        (0.0..=length_m)
            .contains(&t)
            .then_some((offset.abs() - support, t))
    }

    /// The arc length at which the beam's line comes closest to the axis, within the beam.
    fn line_closest(&self, direction: &Vector3<f64>, length_m: f64) -> f64 {
        let a = self.direction();
        let c = self.axis_point();
        let ba = direction.dot(&a);
        let denom = 1.0 - ba * ba;
        if denom < 1e-12 {
            return 0.0;
        }
        ((direction.dot(&c) - ba * c.dot(&a)) / denom).clamp(0.0, length_m)
    }
}

/// The arc length along the beam's line (from the origin along unit `b`) closest to the line
/// through `point` along unit `axis`; None when they are parallel.
fn closest_to_line(b: &Vector3<f64>, point: &Vector3<f64>, axis: &Vector3<f64>) -> Option<f64> {
    let ba = b.dot(axis);
    let denom = 1.0 - ba * ba;
    (denom >= 1e-12).then(|| (b.dot(point) - ba * point.dot(axis)) / denom)
}

/// Signed distance in 2D to {u <= 0, |v| <= half} (the groove's cross-section; see the twin's
/// objects, which cut the same groove).
fn box2d(u: f64, v: f64, half: f64) -> f64 {
    let qv = v.abs() - half;
    if u > 0.0 && qv > 0.0 {
        u.hypot(qv)
    } else {
        u.max(qv)
    }
}

/// The smallest value of `f` on [lo, hi] by golden sections (exact for a unimodal `f`).
fn golden_min(f: &impl Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    // 40 sections narrow a metre to about 4e-9 m.
    for _ in 0..40 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d);
        }
    }
    let t = 0.5 * (a + b);
    (f(t), t)
}

/// A frame whose Z is `z` (unit), X as close to `x_hint` as it can be.
pub fn frame_with_z(z: &Vector3<f64>, x_hint: &Vector3<f64>) -> Matrix3<f64> {
    let z = z.normalize();
    let x = (x_hint - x_hint.dot(&z) * z)
        .try_normalize(1e-9)
        .unwrap_or_else(|| {
            z.cross(&Vector3::x())
                .try_normalize(1e-9)
                .unwrap_or(Vector3::y())
        });
    Matrix3::from_columns(&[x, z.cross(&x), z])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cylinder(centre: [f64; 2], axis: Vector3<f64>, radius: f64) -> Shape {
        let mut parameters = [0.0; MAX_PARAMETERS];
        parameters[4] = radius;
        Shape {
            class: ShapeClass::Cylinder,
            frame: frame_with_z(&axis, &Vector3::x()),
            origin: Vector3::new(centre[0], centre[1], 0.0),
            parameters,
        }
    }

    #[test]
    fn a_beam_tangent_to_a_vertical_cylinder_touches_it_at_the_tangent_length() {
        let (d, r) = (0.6_f64, 0.03_f64);
        let c = cylinder([d, 0.0], Vector3::z(), r);
        // The tangent from the origin makes asin(r / d) with the line to the centre.
        let a = (r / d).asin();
        let b = Vector3::new(a.cos(), -a.sin(), 0.0);
        let (gap, t) = c.segment_contact(&b, 0.98);
        assert!(gap.abs() < 1e-12, "{gap}");
        assert!((t - (d * d - r * r).sqrt()).abs() < 1e-9, "{t}");
    }

    #[test]
    fn recentring_keeps_the_surface_where_it_was() {
        let mut c = cylinder([0.6, 0.05], Vector3::z(), 0.04);
        c.parameters[0] = 0.2;
        c.parameters[1] = -0.1;
        c.parameters[2] = 0.01;
        let r = c.recentred();
        assert_eq!(r.parameters[0], 0.0);
        for q in [
            Vector3::new(0.5, 0.0, 0.1),
            Vector3::new(0.7, 0.1, -0.2),
            Vector3::new(0.6, -0.3, 0.0),
        ] {
            assert!((c.distance(&q) - r.distance(&q)).abs() < 1e-12);
            let by = Vector3::new(0.01, -0.02, 0.03);
            assert!((c.translated(&by).distance(&q) - c.distance(&(q + by))).abs() < 1e-12);
        }
        let mut s = Shape {
            class: ShapeClass::SlottedCylinder,
            ..c
        };
        s.parameters[4] = 0.03;
        s.parameters[5] = 0.02;
        s.parameters[6] = 0.005;
        s.parameters[7] = 0.01;
        let q = s.origin + 0.025 * s.direction() + Vector3::new(-0.025, 0.0, 0.0);
        assert!((s.distance(&q) - s.recentred().distance(&q)).abs() < 1e-12);
    }

    #[test]
    fn the_box_and_the_groove_give_the_distances_of_their_sections() {
        let mut b = Shape {
            class: ShapeClass::Box,
            frame: Matrix3::identity(),
            origin: Vector3::new(0.6, 0.0, 0.0),
            parameters: [0.0; MAX_PARAMETERS],
        };
        b.parameters[5] = 0.02;
        b.parameters[6] = 0.05;
        assert!((b.distance(&Vector3::new(0.5, 0.0, 0.3)) - 0.08).abs() < 1e-12);
        assert!((b.distance(&Vector3::new(0.6, -0.1, 0.0)) - 0.05).abs() < 1e-12);
        assert!((b.distance(&Vector3::new(0.6, 0.0, 0.0)) + 0.02).abs() < 1e-12);
        // A beam sweeping toward the box first meets its near edge: a corner of the section.
        let dir = Vector3::new(0.58, -0.05, 0.0).normalize();
        let (gap, t) = b.segment_contact(&dir, 0.98);
        assert!(gap.abs() < 1e-9 && (t - 0.58_f64.hypot(0.05)).abs() < 1e-6);
        let mut g = Shape {
            class: ShapeClass::SlottedCylinder,
            ..b
        };
        g.parameters = [0.0, 0.0, 0.0, 0.0, 0.03, 0.1, 0.005, 0.01, 0.0][..8]
            .try_into()
            .unwrap();
        // In the groove the surface is 1 cm deeper: a point between the lips is 5 mm off the
        // floor; outside the groove's band the same radius is inside the solid.
        assert!((g.distance(&Vector3::new(0.575, 0.0, 0.1)) - 0.005).abs() < 1e-12);
        assert!((g.distance(&Vector3::new(0.575, 0.0, 0.0)) + 0.005).abs() < 1e-12);
        assert!((g.distance(&Vector3::new(0.55, 0.0, 0.0)) - 0.02).abs() < 1e-12);
        let flat = Vector3::new(1.0, 0.0, 0.1 / 0.55).normalize();
        assert!(g.segment_contact(&flat, 0.98).0 < 0.0);
    }
}
