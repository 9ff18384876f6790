//! The local surface normal from consecutive contacts and the contact wrench.
//!
//! Three kinds of evidence, each a direction the surface contains or the normal follows:
//! - the beam at a side contact lies in the tangent plane (a straight beam that touches a
//!   smooth surface without entering it is tangent to it there);
//! - the chord between two nearby contacted points lies in it, to the points' error across the
//!   surface over the chord's length;
//! - the contact force across the beam points along the normal's part across the beam, to the
//!   friction angle (friction acts within the surface).
//!
//! Each tangent t with angular standard deviation s adds t t^T / s^2 to an information matrix,
//! each force direction f adds (I - f f^T) / s^2; the normal is the eigenvector of the least
//! eigenvalue (the direction that least contradicts the evidence), and the gaps to the other
//! two eigenvalues are the information of its two tilts (their variances are the inverses).

use nalgebra::{Matrix3, Vector3};

/// The angular standard deviation of a force direction as a normal (rad): friction up to 0.3
/// turns it by up to 17 degrees.
pub const FORCE_DIRECTION_STD_RAD: f64 = 0.3;

/// The evidence of one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvidence {
    /// The contacted point (m, world).
    pub point_m: [f64; 3],
    /// Its standard deviation across the surface (m).
    pub point_std_m: f64,
    /// The beam's direction there (unit), when it lay along the surface (a side contact).
    pub tangent: Option<[f64; 3]>,
    /// The beam's direction's angular standard deviation (rad).
    pub tangent_std_rad: f64,
    /// The contact force's direction across the beam (unit, the force on the beam).
    pub force_direction: Option<[f64; 3]>,
}

/// A normal and its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalEstimate {
    /// Outward unit normal (world).
    pub normal: [f64; 3],
    /// The standard deviation of its direction (rad): the two tilts' combined.
    pub std_rad: f64,
}

/// The normal at the last of `contacts` (up to `neighbours` before it count as chords), turned
/// to face `toward` (for example the approach's direction reversed).
pub fn surface_normal(
    contacts: &[ContactEvidence],
    neighbours: usize,
    toward: [f64; 3],
) -> Option<NormalEstimate> {
    let last = contacts.last()?;
    let mut info = Matrix3::zeros();
    let p_last = Vector3::from(last.point_m);
    let first = contacts.len().saturating_sub(neighbours + 1);
    for (k, c) in contacts[first..].iter().enumerate() {
        if let Some(t) = c.tangent {
            let t = Vector3::from(t);
            info += t * t.transpose() / c.tangent_std_rad.max(1e-6).powi(2);
        }
        if let Some(f) = c.force_direction {
            let f = Vector3::from(f);
            info += (Matrix3::identity() - f * f.transpose()) / FORCE_DIRECTION_STD_RAD.powi(2);
        }
        if first + k + 1 < contacts.len() {
            let chord = Vector3::from(c.point_m) - p_last;
            let len = chord.norm();
            let s = (c.point_std_m.powi(2) + last.point_std_m.powi(2)).sqrt();
            if len > 3.0 * s {
                let t = chord / len;
                info += t * t.transpose() * (len / s).powi(2);
            }
        }
    }
    if !info.iter().all(|x| x.is_finite()) {
        return None;
    }
    let eig = info.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let l = order.map(|i| eig.eigenvalues[i]);
    let gaps = [l[1] - l[0], l[2] - l[0]];
    if gaps[0] <= 0.0 {
        return None;
    }
    let mut n = eig.eigenvectors.column(order[0]).into_owned();
    if n.dot(&Vector3::from(toward)) < 0.0 {
        n = -n;
    }
    Some(NormalEstimate {
        normal: n.into(),
        std_rad: (1.0 / gaps[0] + 1.0 / gaps[1]).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beams_along_a_wall_and_the_chords_between_their_contacts_give_its_normal() {
        // A wall x = 0.6 seen by beams tangent to it... a tilted plane instead: normal n.
        let n = Vector3::new(-0.9, 0.3, 0.3).normalize();
        let u = n.cross(&Vector3::z()).normalize();
        let v = n.cross(&u);
        let origin = Vector3::new(0.6, 0.0, 0.0);
        let contacts: Vec<ContactEvidence> = (0..4)
            .map(|k| {
                let p = origin + 0.03 * (k as f64) * v + 0.01 * (k as f64 - 1.5) * u;
                ContactEvidence {
                    point_m: p.into(),
                    point_std_m: 0.001,
                    tangent: Some(((u + 0.2 * v).normalize()).into()),
                    tangent_std_rad: 0.003,
                    force_direction: Some(n.into()),
                }
            })
            .collect();
        let e = surface_normal(&contacts, 3, [-1.0, 0.0, 0.0]).unwrap();
        let angle = Vector3::from(e.normal).angle(&n);
        assert!(angle < 1e-9, "{angle}");
        // Consistent evidence: the uncertainty is what the chords and beams allow, under a degree.
        assert!(e.std_rad < 0.02, "{}", e.std_rad);
    }

    #[test]
    fn one_contact_is_known_only_to_its_force_directions_accuracy() {
        let c = ContactEvidence {
            point_m: [0.6, 0.0, 0.0],
            point_std_m: 0.001,
            tangent: Some([1.0, 0.0, 0.0]),
            tangent_std_rad: 0.003,
            force_direction: Some([0.0, -1.0, 0.0]),
        };
        let e = surface_normal(&[c], 3, [0.0, -1.0, 0.0]).unwrap();
        assert!((Vector3::from(e.normal) - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
        // The tilt about the beam is known only through the force (0.3 rad).
        assert!(
            (e.std_rad - FORCE_DIRECTION_STD_RAD).abs() < 0.01,
            "{}",
            e.std_rad
        );
    }
}
