//! The recogniser against exact geometry: taps made by a straight beam sweeping toward a known
//! primitive, with the twin's kind of noise added, fed back approach after approach.

use antenna_core::Config;
use antenna_core::perception::planner::beam_direction;
use antenna_core::perception::recognizer::transit;
use antenna_core::perception::shapes::{MAX_PARAMETERS, frame_with_z};
use antenna_core::perception::{Approach, Recognizer, Shape, ShapeClass, TapGeometry};
use nalgebra::{Matrix3, Vector3};

struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

const LENGTH_M: f64 = 0.98;
const BEAM_RADIUS_M: f64 = 1e-3;

/// The exact first contact of a straight beam sweeping along `a` with `truth`.
fn touch(truth: &Shape, a: &Approach) -> Option<([f64; 2], f64)> {
    let gap = |s: f64| truth.segment_contact(&beam_direction(a.at(s)), LENGTH_M).0 - BEAM_RADIUS_M;
    if gap(0.0) <= 0.0 {
        return None;
    }
    let n = 400;
    let hit = (1..=n)
        .map(|k| k as f64 / n as f64)
        .find(|&s| gap(s) <= 0.0)?;
    let (mut lo, mut hi) = (hit - 1.0 / n as f64, hit);
    for _ in 0..50 {
        let m = 0.5 * (lo + hi);
        if gap(m) <= 0.0 { hi = m } else { lo = m }
    }
    let pose = a.at(hi);
    Some((
        pose,
        truth.segment_contact(&beam_direction(pose), LENGTH_M).1,
    ))
}

fn explore(truth: &Shape, config: &Config, seed: u64) -> (Recognizer, usize) {
    explore_losing(truth, config, seed, |_| false)
}

/// [`explore`], the taps whose contact point `lost` holds reported as misses (a press that
/// slid off the object).
fn explore_losing(
    truth: &Shape,
    config: &Config,
    seed: u64,
    lost: impl Fn(&Vector3<f64>) -> bool,
) -> (Recognizer, usize) {
    let mut noise = Noise(seed);
    let mut r = Recognizer::new(config).unwrap();
    let lateral = config.recognition.lateral_std_m;
    let arc_std = config.recognition.arc_std_m;
    let mut approaches = 0;
    while let Some(a) = r.next_approach() {
        approaches += 1;
        assert!(approaches < 200, "the recogniser does not stop");
        let contact = touch(truth, &a).filter(|(pose, arc)| !lost(&(*arc * beam_direction(*pose))));
        let tap = contact.map(|(pose, arc)| {
            // Noise across the beam (a tilt of the direction) and along it.
            let b = beam_direction(pose);
            let across = b.cross(&Vector3::z()).normalize();
            let up = across.cross(&b);
            let tilt = (noise.normal() * across + noise.normal() * up) * lateral / arc;
            TapGeometry {
                direction: (b + tilt).normalize().into(),
                origin_m: [0.0; 3],
                arc_m: arc + arc_std * noise.normal(),
                arc_std_m: arc_std,
                lateral_std_m: lateral,
                beam_radius_m: BEAM_RADIUS_M,
                force_direction: None,
            }
        });
        r.record(a, tap);
        r.work_until_ready();
    }
    (r, approaches)
}

fn shape(class: ShapeClass, frame: Matrix3<f64>, origin: Vector3<f64>, p: &[f64]) -> Shape {
    let mut parameters = [0.0; MAX_PARAMETERS];
    parameters[..p.len()].copy_from_slice(p);
    Shape {
        class,
        frame,
        origin,
        parameters,
    }
}

fn tilted(x: f64, y: f64) -> Matrix3<f64> {
    frame_with_z(&Vector3::new(x, y, 1.0), &Vector3::x())
}

#[test]
fn a_tilted_cylinder_is_recognised_with_its_radius_and_axis() {
    let config = Config::default();
    let frame = tilted(0.2, -0.15);
    let truth = shape(
        ShapeClass::Cylinder,
        frame,
        Vector3::new(0.6, 0.05, 0.0),
        &[0.0, 0.0, 0.0, 0.0, 0.035],
    );
    let (r, approaches) = explore(&truth, &config, 7);
    let rec = r.recognition();
    assert_eq!(rec.class, ShapeClass::Cylinder, "weights {:?}", rec.weights);
    let fit = rec.fit.unwrap();
    assert!(
        (fit.shape.parameters[4] - 0.035).abs() < 0.002,
        "{:?}",
        fit.shape
    );
    let axis = fit.shape.direction().angle(&truth.direction()).to_degrees();
    assert!(axis < 3.0, "axis off by {axis} deg");
    assert!(rec.converged, "{approaches} approaches");
}

// A box and a slotted cylinder are left out: from one base the beam meets a box only at the two
// edges of its silhouette, which a cylinder explains as well unless their depths differ by more
// than the arc lengths' noise, and a groove needs two of the grid's levels in it. The laboratory
// sweep measures how often each is told (`reproduce recognition`, tests/test_recognition.py).
#[test]
fn a_sphere_and_a_plane_are_told_from_the_other_classes() {
    let config = Config::default();
    let id = Matrix3::identity();
    let cases = [
        shape(
            ShapeClass::Sphere,
            id,
            Vector3::zeros(),
            &[0.6, -0.03, 0.0, 0.05],
        ),
        shape(
            ShapeClass::Plane,
            frame_with_z(&Vector3::new(0.2, -0.1, 1.0), &Vector3::x()),
            Vector3::zeros(),
            &[0.0, 0.0, -0.3],
        ),
    ];
    for truth in cases {
        let (r, approaches) = explore(&truth, &config, 11);
        let rec = r.recognition();
        assert_eq!(
            rec.class, truth.class,
            "{:?}: weights {:?} after {approaches} approaches",
            truth.class, rec.weights
        );
    }
}

/// Whether a straight beam anywhere on the way between two approaches' starts (the legs the
/// task moves along) or at the next start enters `truth`.
fn way_enters(truth: &Shape, from: [f64; 2], to: [f64; 2], r: &Recognizer) -> bool {
    let legs = transit(
        from,
        to,
        r.anchor_azimuth_rad(),
        r.config().transit_attitude_rad,
    );
    legs.iter().flatten().any(|leg| {
        (0..=50).any(|k| {
            let pose = leg.at(k as f64 / 50.0);
            truth.segment_contact(&beam_direction(pose), LENGTH_M).0 < BEAM_RADIUS_M
        })
    })
}

#[test]
fn a_sphere_that_loses_low_presses_is_recognised_without_resweeping_misses_or_crossing_it() {
    let config = Config::default();
    // Off to one side at the beam's height: the grid's lowest levels pass below it.
    let truth = shape(
        ShapeClass::Sphere,
        Matrix3::identity(),
        Vector3::zeros(),
        &[0.6, -0.17, 0.0, 0.064],
    );
    // Presses below its equator slide off, as on the twin: those approaches read as misses.
    let centre_z = truth.parameters[2];
    let (r, _) = explore_losing(&truth, &config, 3, |p| p.z < centre_z - 0.02);
    let records = r.records();
    let misses: Vec<_> = records.iter().filter(|x| x.tap.is_none()).collect();
    for (i, a) in misses.iter().enumerate() {
        for b in &misses[i + 1..] {
            assert_ne!(a.approach, b.approach, "a missed sweep made again");
        }
    }
    for pair in records.windows(2) {
        assert!(
            !way_enters(&truth, pair[0].approach.start, pair[1].approach.start, &r),
            "the way from {:?} to {:?} enters the sphere",
            pair[0].approach,
            pair[1].approach
        );
    }
    assert_eq!(r.recognition().class, ShapeClass::Sphere);
}
