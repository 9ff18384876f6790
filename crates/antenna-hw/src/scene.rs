//! The antenna as a 3D scene, in plain geometry: the beam of eq. (19) as points along it, on the
//! twin its true beam beside it ([`crate::truth`]), the observer's tip, the contact point with
//! the sensor's force, the configuration's objects, and the frames world -> base -> sensor.
//! World frame, metres, quaternions (x, y, z, w).
//!
//! One scene, two encodings: the logs write it as `foxglove_msgs/msg/SceneUpdate` in CDR
//! (`logging::ros2`), the live view as `foxglove.SceneUpdate` in protobuf
//! (`telemetry::foxglove`), so that a log replayed in Foxglove shows what the live view did.

use antenna_core::config::{Config, ObjectConfig};
use antenna_core::estimation::position::{BeamPositionEstimator, EstimatorError};
use antenna_core::frames;
use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};

use crate::protocol::state::AntennaState;
use crate::truth::TruthTap;

/// The engine's world frame (its origin at the beam's base; a robot mounted elsewhere
/// republishes world -> base).
pub const WORLD_FRAME: &str = "world";
/// The frame of the state's positions: the world frame, at the beam's base. Its length
/// matters to the logs: the state's header then ends on an 8-byte boundary.
pub const BASE_FRAME: &str = "base_link";
/// The force/torque sensor's frame (X', Y', Z'), turned by the motors about the base.
pub const SENSOR_FRAME: &str = "sensor_link";

/// Points along the drawn beam, base and tip included.
pub const BEAM_POINTS: usize = 21;
/// How often a scene is drawn: what a 3D panel shows, and 20 ticks at 1 kHz.
pub const SCENE_HZ: f64 = 50.0;
/// The beam's line in the scene (m): thicker than the 2 mm rod, so that it shows from afar.
pub const BEAM_THICKNESS_M: f64 = 0.004;
/// The force arrow's scale (m per N) and longest shaft (m).
pub const FORCE_SCALE_M_PER_N: f64 = 0.1;
pub const FORCE_SHAFT_MAX_M: f64 = 0.3;

pub type Rgba = [f64; 4];
pub const BEAM_COLOR: Rgba = [0.1, 0.6, 1.0, 1.0];
/// The twin's true beam: thinner than the estimate, so that both show where they overlap.
pub const TRUE_BEAM_COLOR: Rgba = [0.2, 0.85, 0.3, 1.0];
pub const TRUE_BEAM_THICKNESS_M: f64 = 0.002;
pub const OBSERVED_TIP_COLOR: Rgba = [1.0, 0.6, 0.1, 0.9];
pub const CONTACT_COLOR: Rgba = [1.0, 0.2, 0.2, 1.0];
pub const OBJECT_COLOR: Rgba = [0.6, 0.6, 0.65, 0.6];
pub const PLANE_COLOR: Rgba = [0.5, 0.5, 0.5, 0.3];

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: [f64; 3],
    /// A unit quaternion (x, y, z, w).
    pub orientation: [f64; 4],
}

impl Pose {
    pub fn at(position: [f64; 3]) -> Self {
        Self {
            position,
            orientation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    fn new(position: Vector3<f64>, q: &UnitQuaternion<f64>) -> Self {
        Self {
            position: position.into(),
            orientation: quaternion(q),
        }
    }
}

/// The solids Foxglove's scenes draw, each sized by its bounding box along its own axes (a
/// cylinder's axis is its Z).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solid {
    Cube,
    Sphere,
    Cylinder,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Primitive {
    pub solid: Solid,
    pub pose: Pose,
    /// Extents along the primitive's X, Y, Z (m): a sphere's or a cylinder's diameters.
    pub size: [f64; 3],
    pub color: Rgba,
}

/// An arrow along its pose's X.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrow {
    pub pose: Pose,
    pub shaft_length: f64,
    pub shaft_diameter: f64,
    pub head_length: f64,
    pub head_diameter: f64,
    pub color: Rgba,
}

/// The contact the engine located, with the sensor's force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactMark {
    pub point: Primitive,
    pub force: Arrow,
}

/// One tick's scene: what changes from tick to tick (the objects do not: [`SceneBuilder`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BeamScene {
    pub tick: u64,
    pub wake_ns: u64,
    /// The beam of eq. (19), base first; empty when the state's angles or torques are not
    /// finite (a sensor fault).
    pub beam: Vec<[f64; 3]>,
    /// Whether the run tells its true beam (the twin's does): the scene then has the entity
    /// `true_beam`, with the points of [`BeamScene::true_beam`].
    pub tells_truth: bool,
    /// The true beam at the state's instant, base first ([`BEAM_POINTS`] points); empty when
    /// the run tells no truth, or its truth for this tick was not kept.
    pub true_beam: Vec<[f64; 3]>,
    pub observed_tip: Option<Primitive>,
    pub contact: Option<ContactMark>,
    /// The sensor frame in the base frame.
    pub sensor_rotation: [f64; 4],
}

impl BeamScene {
    /// The true beam of `state` from `tap` (a run that tells its truth), or none; its buffer
    /// is reused.
    pub fn take_truth(&mut self, tap: Option<&TruthTap>, state: &AntennaState) {
        self.tells_truth = tap.is_some();
        match tap {
            Some(t) => {
                let found = t.find(state.tick[0], state.time_s[0], &mut self.true_beam);
                if found && !self.true_beam.iter().flatten().all(|v| v.is_finite()) {
                    self.true_beam.clear();
                }
            }
            None => self.true_beam.clear(),
        }
    }
}

/// Draws the scenes of runs of one configuration.
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    estimator: BeamPositionEstimator,
    objects: Vec<Primitive>,
}

impl SceneBuilder {
    pub fn from_config(config: &Config) -> Result<Self, EstimatorError> {
        Ok(Self {
            estimator: BeamPositionEstimator::from_config(config)?,
            objects: objects(&config.objects),
        })
    }

    /// The configuration's objects, in the world frame.
    pub fn objects(&self) -> &[Primitive] {
        &self.objects
    }

    /// `scene` redrawn for `state`; its beam's buffer is reused, so this allocates nothing
    /// once the buffer has grown.
    pub fn update(&self, state: &AntennaState, scene: &mut BeamScene) {
        scene.tick = state.tick[0];
        scene.wake_ns = state.wake_ns[0];
        scene.sensor_rotation = sensor_rotation(state.encoder_rad);
        scene.beam.clear();
        let length = self.estimator.tip_length_m();
        for i in 0..BEAM_POINTS {
            // Clamped: the last point's product may round past the tip, off the beam.
            let x = (length * i as f64 / (BEAM_POINTS - 1) as f64).min(length);
            match self
                .estimator
                .estimate(x, state.encoder_rad, state.coupling_torque_nm)
            {
                Some(e) => scene.beam.push(e.position_m),
                None => {
                    scene.beam.clear();
                    break;
                }
            }
        }
        let observed = state.observed_tip_position_m;
        scene.observed_tip = observed.iter().all(|v| v.is_finite()).then(|| Primitive {
            solid: Solid::Sphere,
            pose: Pose::at(observed),
            size: [0.015; 3],
            color: OBSERVED_TIP_COLOR,
        });
        scene.contact = contact(state);
    }
}

/// The rotation of the sensor frame in the base frame (`frames::rotated_to_world`), as a unit
/// quaternion (x, y, z, w).
pub fn sensor_rotation(encoder_rad: [f64; 2]) -> [f64; 4] {
    quaternion(&rotation(encoder_rad))
}

fn rotation(encoder_rad: [f64; 2]) -> UnitQuaternion<f64> {
    let m: Matrix3<f64> = frames::rotated_to_world(encoder_rad[0], encoder_rad[1]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

fn quaternion(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

fn contact(state: &AntennaState) -> Option<ContactMark> {
    let point = state.contact_point_m;
    if state.contact_state[0] == 0 || !point.iter().all(|v| v.is_finite()) {
        return None;
    }
    // The sensor reads the beam's push on it: in a quasi-static contact, the object's push on
    // the beam (less the beam's weight), turned from the sensor frame to the world's.
    let force = rotation(state.encoder_rad) * Vector3::from(state.force_n);
    let n = force.norm();
    if !(n.is_finite() && n > 0.0) {
        return None;
    }
    Some(ContactMark {
        point: Primitive {
            solid: Solid::Sphere,
            pose: Pose::at(point),
            size: [0.01; 3],
            color: CONTACT_COLOR,
        },
        force: Arrow {
            pose: Pose::new(point.into(), &turn(&Vector3::x(), &(force / n))),
            shaft_length: (FORCE_SCALE_M_PER_N * n).min(FORCE_SHAFT_MAX_M),
            shaft_diameter: 0.004,
            head_length: 0.02,
            head_diameter: 0.012,
            color: CONTACT_COLOR,
        },
    })
}

/// The rotation that turns `from` onto `to` (a half turn about a perpendicular when opposite).
fn turn(from: &Vector3<f64>, to: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(from, to).unwrap_or_else(|| {
        let axis = if from.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(from.cross(&axis)),
            std::f64::consts::PI,
        )
    })
}

fn unit_or_z(v: &[f64; 3]) -> Vector3<f64> {
    let v = Vector3::from(*v);
    let n = v.norm();
    if n > 0.0 && n.is_finite() {
        v / n
    } else {
        Vector3::z()
    }
}

/// The configuration's objects as primitives, in the world frame.
pub fn objects(objects: &[ObjectConfig]) -> Vec<Primitive> {
    let mut out = Vec::new();
    let cylinder = |base: &[f64; 3], axis: &Vector3<f64>, radius: f64, from: f64, to: f64| {
        let centre = Vector3::from(*base) + axis * (0.5 * (from + to));
        Primitive {
            solid: Solid::Cylinder,
            pose: Pose::new(centre, &turn(&Vector3::z(), axis)),
            size: [2.0 * radius, 2.0 * radius, to - from],
            color: OBJECT_COLOR,
        }
    };
    for o in objects {
        match o {
            ObjectConfig::Plane { point_m, normal } => {
                // A thin square slab, 2 m wide, its top face on the plane.
                let n = unit_or_z(normal);
                out.push(Primitive {
                    solid: Solid::Cube,
                    pose: Pose::new(
                        Vector3::from(*point_m) - n * 0.0005,
                        &turn(&Vector3::z(), &n),
                    ),
                    size: [2.0, 2.0, 0.001],
                    color: PLANE_COLOR,
                });
            }
            ObjectConfig::Cylinder {
                base_m,
                axis,
                radius_m,
                length_m,
            } => out.push(cylinder(
                base_m,
                &unit_or_z(axis),
                *radius_m,
                0.0,
                *length_m,
            )),
            ObjectConfig::SlottedCylinder {
                base_m,
                axis,
                radius_m,
                length_m,
                slot_bottom_m,
                slot_top_m,
                slot_depth_m,
            } => {
                let a = unit_or_z(axis);
                out.push(cylinder(base_m, &a, *radius_m, 0.0, *slot_bottom_m));
                out.push(cylinder(
                    base_m,
                    &a,
                    radius_m - slot_depth_m,
                    *slot_bottom_m,
                    *slot_top_m,
                ));
                out.push(cylinder(base_m, &a, *radius_m, *slot_top_m, *length_m));
            }
            ObjectConfig::Sphere { center_m, radius_m } => out.push(Primitive {
                solid: Solid::Sphere,
                pose: Pose::at(*center_m),
                size: [2.0 * radius_m; 3],
                color: OBJECT_COLOR,
            }),
            ObjectConfig::Box {
                center_m,
                half_extents_m,
                yaw_rad,
                pitch_rad,
            } => {
                // Yaw about Z, then pitch about the new Y: intrinsic rotations, composed so.
                let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), *yaw_rad)
                    * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), *pitch_rad);
                out.push(Primitive {
                    solid: Solid::Cube,
                    pose: Pose::new(Vector3::from(*center_m), &q),
                    size: half_extents_m.map(|h| 2.0 * h),
                    color: OBJECT_COLOR,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(p: &Pose) -> UnitQuaternion<f64> {
        let [x, y, z, w] = p.orientation;
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z))
    }

    #[test]
    fn a_beam_upright_without_torque_is_a_straight_line_one_beam_long_evenly_divided() {
        let config = Config::default();
        let builder = SceneBuilder::from_config(&config).unwrap();
        // Pointing straight up: eq. (13)'s gravity term, cos(theta2), vanishes, so a beam
        // carrying no torque has no deflection at all.
        let state = AntennaState {
            encoder_rad: [0.4, std::f64::consts::FRAC_PI_2],
            ..Default::default()
        };
        let mut scene = BeamScene::default();
        builder.update(&state, &mut scene);
        assert_eq!(scene.beam.len(), BEAM_POINTS);
        assert!(Vector3::from(scene.beam[0]).norm() < 1e-12);
        let tip = Vector3::from(scene.beam[BEAM_POINTS - 1]);
        assert!((tip - Vector3::z() * config.beam.length_m).norm() < 1e-9);
        let r = rotation(state.encoder_rad);
        assert!((r * Vector3::x() - Vector3::z()).norm() < 1e-12);
        for (i, p) in scene.beam.iter().enumerate() {
            let along = config.beam.length_m * i as f64 / (BEAM_POINTS - 1) as f64;
            assert!((Vector3::from(*p) - Vector3::z() * along).norm() < 1e-9);
        }
    }

    #[test]
    fn a_state_with_a_non_finite_angle_draws_no_beam_and_no_contact() {
        let builder = SceneBuilder::from_config(&Config::default()).unwrap();
        let state = AntennaState {
            encoder_rad: [f64::NAN, 0.0],
            contact_state: [1],
            contact_point_m: [0.3, 0.0, 0.0],
            force_n: [0.0, 0.1, 0.0],
            observed_tip_position_m: [f64::NAN; 3],
            ..Default::default()
        };
        let mut scene = BeamScene {
            beam: vec![[1.0; 3]; 3],
            ..Default::default()
        };
        builder.update(&state, &mut scene);
        assert!(scene.beam.is_empty() && scene.contact.is_none() && scene.observed_tip.is_none());
    }

    #[test]
    fn the_force_arrow_points_along_the_sensors_force_turned_into_the_world() {
        let builder = SceneBuilder::from_config(&Config::default()).unwrap();
        // Azimuth a quarter turn: the sensor's Y' is the world's -X.
        let state = AntennaState {
            encoder_rad: [std::f64::consts::FRAC_PI_2, 0.0],
            contact_state: [1],
            contact_point_m: [0.0, 0.3, 0.0],
            force_n: [0.0, 0.5, 0.0],
            ..Default::default()
        };
        let mut scene = BeamScene::default();
        builder.update(&state, &mut scene);
        let c = scene.contact.expect("a contact is drawn");
        let along = q(&c.force.pose) * Vector3::x();
        assert!((along - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((c.force.shaft_length - 0.05).abs() < 1e-12);
        assert_eq!(c.point.pose.position, [0.0, 0.3, 0.0]);
    }

    #[test]
    fn a_slotted_cylinder_is_three_coaxial_cylinders_the_slot_narrower() {
        let slotted = ObjectConfig::SlottedCylinder {
            base_m: [0.5, 0.0, -0.2],
            axis: [0.0, 0.0, 2.0],
            radius_m: 0.05,
            length_m: 0.4,
            slot_bottom_m: 0.1,
            slot_top_m: 0.15,
            slot_depth_m: 0.02,
        };
        let drawn = objects(&[slotted]);
        assert_eq!(drawn.len(), 3);
        let heights: Vec<f64> = drawn.iter().map(|p| p.size[2]).collect();
        assert!((heights.iter().sum::<f64>() - 0.4).abs() < 1e-12);
        assert!((drawn[1].size[0] - 0.06).abs() < 1e-12 && (drawn[0].size[0] - 0.1).abs() < 1e-12);
        // The slot's centre is 0.125 m up the axis from the base.
        let c = Vector3::from(drawn[1].pose.position);
        assert!((c - Vector3::new(0.5, 0.0, -0.075)).norm() < 1e-12);
        for p in &drawn {
            assert!((q(&p.pose) * Vector3::z() - Vector3::z()).norm() < 1e-12);
        }
    }

    #[test]
    fn a_tilted_cylinder_turns_its_z_onto_its_axis() {
        let axis = Vector3::new(1.0, 0.0, 1.0).normalize();
        let drawn = objects(&[ObjectConfig::Cylinder {
            base_m: [0.0; 3],
            axis: axis.into(),
            radius_m: 0.03,
            length_m: 0.2,
        }]);
        let p = &drawn[0];
        assert!((q(&p.pose) * Vector3::z() - axis).norm() < 1e-12);
        assert!((Vector3::from(p.pose.position) - axis * 0.1).norm() < 1e-12);
    }
}
