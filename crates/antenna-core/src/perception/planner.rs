//! The approach planner: straight moves in joint space, as smooth as every reference
//! ([`crate::trajectory::JointMove`], C4), aimed so the beam meets the surface along its normal.
//!
//! The beam's point at arc length x moves, for joint rates (theta1', theta2'), at
//! x (cos theta2 e_az theta1' + e_att theta2'), e_az = (-sin theta1, cos theta1, 0) and
//! e_att = (-sin theta2 cos theta1, -sin theta2 sin theta1, cos theta2): every motion lies across
//! the beam. At a side contact the normal lies across the beam too (the beam is tangent to the
//! surface), so the joint direction (-n . e_az / cos theta2, -n . e_att) drives the contact
//! point straight into the surface: the paper's 90-degree orientation, where its estimators are
//! most accurate (Tables 5-6). At a tip contact the normal's part along the beam cannot be
//! followed and the planner takes the rest.

use nalgebra::Vector3;

/// The joint limits the planner keeps to (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    pub azimuth_rad: [f64; 2],
    pub attitude_rad: [f64; 2],
}

impl Workspace {
    pub fn contains(&self, pose: [f64; 2]) -> bool {
        (self.azimuth_rad[0]..=self.azimuth_rad[1]).contains(&pose[0])
            && (self.attitude_rad[0]..=self.attitude_rad[1]).contains(&pose[1])
    }
    pub fn clamp(&self, pose: [f64; 2]) -> [f64; 2] {
        [
            pose[0].clamp(self.azimuth_rad[0], self.azimuth_rad[1]),
            pose[1].clamp(self.attitude_rad[0], self.attitude_rad[1]),
        ]
    }
}

/// A straight approach in joint space, from a pose known to be free toward (and past) where
/// the surface is expected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    pub start: [f64; 2],
    pub end: [f64; 2],
}

impl Approach {
    /// The unit direction of the move in joint space.
    pub fn direction(&self) -> [f64; 2] {
        let d = [self.end[0] - self.start[0], self.end[1] - self.start[1]];
        let n = d[0].hypot(d[1]);
        if n > 0.0 {
            [d[0] / n, d[1] / n]
        } else {
            [1.0, 0.0]
        }
    }
    pub fn length_rad(&self) -> f64 {
        (self.end[0] - self.start[0]).hypot(self.end[1] - self.start[1])
    }
    /// The pose a fraction `s` along the move.
    pub fn at(&self, s: f64) -> [f64; 2] {
        [
            self.start[0] + s * (self.end[0] - self.start[0]),
            self.start[1] + s * (self.end[1] - self.start[1]),
        ]
    }
}

/// The straight beam's direction at joint angles (azimuth, attitude).
pub fn beam_direction(pose: [f64; 2]) -> Vector3<f64> {
    let (s1, c1) = pose[0].sin_cos();
    let (s2, c2) = pose[1].sin_cos();
    Vector3::new(c2 * c1, c2 * s1, s2)
}

/// The world velocity of the beam's point at arc length 1 for the joint direction `d`.
pub fn point_motion(pose: [f64; 2], d: [f64; 2]) -> Vector3<f64> {
    let (s1, c1) = pose[0].sin_cos();
    let (s2, c2) = pose[1].sin_cos();
    let e_az = Vector3::new(-s1, c1, 0.0);
    let e_att = Vector3::new(-s2 * c1, -s2 * s1, c2);
    c2 * d[0] * e_az + d[1] * e_att
}

/// The joint direction (unit in the metric of the point's motion) that drives the beam's point
/// at `pose` along `-normal`, and the angle that motion makes with `-normal` (rad; zero at a
/// side contact). None when the normal lies along the beam.
pub fn into_surface(pose: [f64; 2], normal: &Vector3<f64>) -> Option<([f64; 2], f64)> {
    let (s1, c1) = pose[0].sin_cos();
    let (s2, c2) = pose[1].sin_cos();
    let e_az = Vector3::new(-s1, c1, 0.0);
    let e_att = Vector3::new(-s2 * c1, -s2 * s1, c2);
    let (a, b) = (-normal.dot(&e_az), -normal.dot(&e_att));
    let across = a.hypot(b);
    if across < 1e-6 || c2.abs() < 1e-6 {
        return None;
    }
    let d = [a / (across * c2), b / across];
    let motion = point_motion(pose, d);
    Some((d, motion.angle(&(-normal))))
}

/// The approach through `contact_pose` (where the beam is expected to touch) along the joint
/// direction `d` (as [`into_surface`] gives), starting `back_rad` before it (in the point's
/// motion metric) and ending `over_rad` past it, clipped to the workspace along the line; None
/// when the contact pose lies outside it or the clipped start is not at least a quarter of
/// `back_rad` before it.
pub fn approach_through(
    contact_pose: [f64; 2],
    d: [f64; 2],
    back_rad: f64,
    over_rad: f64,
    workspace: &Workspace,
) -> Option<Approach> {
    if !workspace.contains(contact_pose) {
        return None;
    }
    let speed = point_motion(contact_pose, d).norm();
    if speed.is_nan() || speed <= 1e-9 {
        return None;
    }
    let unit = [d[0] / speed, d[1] / speed];
    let clip = |sign: f64, reach: f64| {
        // The largest fraction of `reach` along sign * unit that stays within the limits.
        let mut s: f64 = reach;
        for (i, lim) in [workspace.azimuth_rad, workspace.attitude_rad]
            .iter()
            .enumerate()
        {
            let v = sign * unit[i];
            if v > 0.0 {
                s = s.min((lim[1] - contact_pose[i]) / v);
            } else if v < 0.0 {
                s = s.min((lim[0] - contact_pose[i]) / v);
            }
        }
        s.max(0.0)
    };
    let back = clip(-1.0, back_rad);
    let over = clip(1.0, over_rad);
    if back < 0.25 * back_rad {
        return None;
    }
    Some(Approach {
        start: [
            contact_pose[0] - back * unit[0],
            contact_pose[1] - back * unit[1],
        ],
        end: [
            contact_pose[0] + over * unit[0],
            contact_pose[1] + over * unit[1],
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_planned_motion_meets_a_tilted_cylinders_side_along_its_normal() {
        // A beam tangent to a cylinder whose axis leans 30 degrees across the beam: the
        // normal there has a vertical part a horizontal sweep would meet at 30 degrees.
        let pose = [0.1, 0.05];
        let b = beam_direction(pose);
        let axis = (Vector3::z() + 0.577 * b.cross(&Vector3::z()).normalize()).normalize();
        let normal = -axis.cross(&b).normalize();
        let (d, angle) = into_surface(pose, &normal).unwrap();
        assert!(angle < 1e-9, "{angle}");
        let horizontal = point_motion(pose, [1.0, 0.0]);
        let sign = if horizontal.dot(&normal) < 0.0 {
            1.0
        } else {
            -1.0
        };
        let oblique = (sign * horizontal).angle(&(-normal)).to_degrees();
        assert!((oblique - 30.0).abs() < 0.5, "{oblique}");
        let ws = Workspace {
            azimuth_rad: [-0.6, 0.6],
            attitude_rad: [-0.4, 0.4],
        };
        let a = approach_through(pose, d, 0.2, 0.1, &ws).unwrap();
        let motion = point_motion(pose, a.direction());
        assert!(motion.angle(&(-normal)) < 1e-9);
        assert!(ws.contains(a.start) && ws.contains(a.end));
    }

    #[test]
    fn an_approach_is_clipped_to_the_joint_limits_along_its_line() {
        let ws = Workspace {
            azimuth_rad: [-0.2, 0.2],
            attitude_rad: [-0.4, 0.4],
        };
        let a = approach_through([0.0, 0.0], [1.0, 0.0], 0.5, 0.5, &ws).unwrap();
        assert!((a.start[0] + 0.2).abs() < 1e-12 && (a.end[0] - 0.2).abs() < 1e-12);
        assert!(approach_through([0.19, 0.0], [-1.0, 0.0], 0.5, 0.1, &ws).is_none());
        assert!(approach_through([0.3, 0.0], [1.0, 0.0], 0.1, 0.1, &ws).is_none());
    }
}
