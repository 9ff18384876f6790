//! Frames, named once for the whole project.
//!
//! - World frame X, Y, Z: fixed, Z up (gravity is -Z), origin at the beam's base, which lies on
//!   both motor axes. Motor 1 (azimuth, theta1) turns about Z; motor 2 (attitude, theta2) tilts
//!   the beam up from the horizontal plane.
//! - Rotated (sensor) frame X', Y', Z' of Fig. 1b: the frame carried by the motors. X' lies along
//!   the undeflected beam, Z' is perpendicular to it in the vertical plane that contains it
//!   (pointing up when theta2 = 0), and Y' = Z' x X' is horizontal.
//!
//! In X', Y', Z' the beam's weight reads (-m g sin theta2, 0, -m g cos theta2) and its torque
//! about the base (0, m g l cos theta2 / 2, 0), as in section 4.2 of the paper. The azimuthal
//! beam deflection is along Y', the attitude deflection along Z'.
//!
//! Sign of the coupling torques (eq. 2): Gamma_i^coup is the torque the base applies to the beam
//! about motor i's positive rotation axis, so that Gamma = J theta'' for a rigid beam. The
//! force/torque sensor reads the wrench the beam applies to the sensor, hence
//! Gamma_1^coup = -Gamma_z' and Gamma_2^coup = +Gamma_y' (positive theta2 turns about -Y').
//! (The paper's text states the opposite signs for Psi_1 and Psi_2; with its own gravity wrench
//! and eq. 19, the signs above are the consistent ones.)

use nalgebra::{Matrix3, Vector3};

/// Rotation from the rotated frame X', Y', Z' to the world frame: its columns are X', Y', Z'
/// expressed in world coordinates.
pub fn rotated_to_world(theta1: f64, theta2: f64) -> Matrix3<f64> {
    rotated_to_world_trig(theta1.sin_cos(), theta2.sin_cos())
}

/// [`rotated_to_world`] from the sines and cosines (s1, c1), (s2, c2) of the motor angles.
pub fn rotated_to_world_trig((s1, c1): (f64, f64), (s2, c2): (f64, f64)) -> Matrix3<f64> {
    Matrix3::new(
        c2 * c1,
        -s1,
        -s2 * c1, //
        c2 * s1,
        c1,
        -s2 * s1, //
        s2,
        0.0,
        c2,
    )
}

/// The coupling torques (Gamma_1^coup, Gamma_2^coup) of eq. (2) from the sensor's torque in
/// X', Y', Z' (the beam-on-sensor wrench): (-Gamma_z', +Gamma_y').
pub fn coupling_torques(sensor_torque_nm: &[f64; 3]) -> [f64; 2] {
    [-sensor_torque_nm[2], sensor_torque_nm[1]]
}

/// Spherical angles (azimuth phi1, elevation phi2) of a world point seen from the base, the
/// tip angles of the paper.
pub fn spherical_angles(p: &Vector3<f64>) -> (f64, f64) {
    // (sqrt of the sum, not hypot: these are lengths of a metre, and hypot is slow.)
    let horizontal = (p.x * p.x + p.y * p.y).sqrt();
    (p.y.atan2(p.x), p.z.atan2(horizontal))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_frame_is_orthonormal_and_right_handed() {
        let r = rotated_to_world(0.7, -0.3);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        assert!((r.determinant() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn gravity_in_rotated_frame_matches_the_paper() {
        let theta2 = 0.4_f64;
        let r = rotated_to_world(1.1, theta2);
        let g_world = Vector3::new(0.0, 0.0, -1.0);
        let g_rot = r.transpose() * g_world;
        assert!((g_rot.x + theta2.sin()).abs() < 1e-14);
        assert!(g_rot.y.abs() < 1e-14);
        assert!((g_rot.z + theta2.cos()).abs() < 1e-14);
    }

    #[test]
    fn undeflected_beam_points_at_the_motor_angles() {
        let r = rotated_to_world(0.5, 0.2);
        let (phi1, phi2) = spherical_angles(&(r * Vector3::x()));
        assert!((phi1 - 0.5).abs() < 1e-14 && (phi2 - 0.2).abs() < 1e-14);
    }
}
