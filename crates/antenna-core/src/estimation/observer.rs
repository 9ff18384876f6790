//! A dynamic observer of the beam (the paper's future work, section 7): a Kalman filter on the
//! first three bending modes of each plane, driven by the motor angles and corrected by the
//! coupling torques, with the motor's velocity from a second filter driven by the voltages.
//!
//! **The model.** In the frame carried by the motors, a rigid rotation of the base accelerates
//! the point at arc length x by x alpha_i across the beam, and the beam's relative deflection is
//! `w_i(x) = -sum_k c_k(x) Gamma_ik` with `c_k(x) = psi_k(x) / (EI psi_k''(0))` (eq. 11 of the
//! paper, mode by mode: eq. 19 is its first term) and each modal torque obeying
//! `Gamma_k'' + 2 zeta_k omega_k Gamma_k' + omega_k^2 Gamma_k = r_k alpha` (eq. 2's
//! `r_k s^2 / (s^2 + 2 sigma s + omega^2)`, the residues `r_k = omega_k^2 J_k` of the beam's
//! Euler-Bernoulli modes). The frame's accelerations per unit length are
//! `alpha_1 = theta1'' cos theta2 - 2 theta1' theta2' sin theta2` (Coriolis) and
//! `alpha_2 = theta2'' + theta1'^2 sin theta2 cos theta2` (centrifugal): in the paper's combined
//! 45 degree move the last terms alone bend the beam by as much as eq. (19)'s whole error.
//!
//! **No derivative of an encoder.** Each mode's state is (delta_k, v_k) with
//! `delta' = omega v - rho`, `v' = -omega delta - 2 zeta omega v`,
//! `Gamma_k = r_k (-delta - 2 zeta v)`, driven by the frame's rate `rho` (rho' = alpha): over a
//! tick `rho` is the encoders' increment over the tick (a first-order hold on the angle, exact
//! for a motor turning at constant rate within the tick), plus the running integral of the
//! Coriolis and centrifugal terms, which need the rates only. A constant rate bends nothing,
//! so the rate's offset is irrelevant and is moved out of the input when it grows (exactly:
//! the response to a constant rate is a constant state).
//!
//! **Noise from the sensors' models.** The measurement noise is the force/torque sensor's:
//! its white and band-limited noise and its quantisation (`sensors.force_torque`). The process
//! noise is the encoders' quantisation (`sensors.encoder.resolution_rad`) as an error of the
//! rate input, `2 q^2 / 12 / T^2` per tick. The filter starts at its steady state (the gains
//! and covariance of the discrete Riccati equation, solved once) and carries its covariance
//! from tick to tick, so that it stays there until a contact's end makes the state uncertain:
//! a step costs some thousand flops and allocates nothing. Its innovations (measured minus
//! predicted torque) with their standard deviations are an output: what the free beam's model
//! cannot explain, a contact above all (the fast taps detect with them). The sensor's latency
//! (`sensors.force_torque.delay_samples`) is handled exactly: the filter corrects the state of
//! the tick a reading belongs to and predicts it to the present with the rates measured since.
//!
//! **Contact.** A contact pins the beam and makes the free modes the wrong model. The engine
//! tells the observer ([`ObserverInput::contact_arc_m`]) while its task acts on a contact it
//! detected (presses, holds, releases, or touches in a fast tap), with the arc length where it
//! knows the contact to be; a latched detector alone is not enough (under motor control only
//! the ringing free beam fires them, the paper's Figs. 12b and 13b). In contact the
//! beam is quasi-static: the deflection is the cantilever's under a point load there,
//! `w(x) = -Gamma x^2 (3a - x) / (6 EI a)` up to a and straight beyond, from the measured
//! torque; the modal filter stops. When the contact ends, the modes restart from that shape
//! at rest relative to the base, its torque split over the modes as a static point load's
//! (`Gamma_k / Gamma = -2 psi_k(a) / ((beta_k l)^2 a / l)`, which sums to 1 over all modes),
//! each mode's states as uncertain as three times the contact's torque would make them: the
//! filter's gain then grows and the readings settle the modes within a few hundred ticks. The
//! pinned shape misses the beam's ringing in contact (an impact rings the overhang and the
//! pinned beam's own modes): at the tip it is some millimetres off during a press.
//!
//! The motors: eq. (1) of each motor (Table 2), the Coulomb friction's sign from the estimated
//! rate (or from the voltage at rest), corrected by the encoder; its process noise is the
//! whole Coulomb friction as an unknown acceleration (its value and its sign at a reversal are
//! what the model knows least). Its rates give the points' world velocities.

use nalgebra::{SMatrix, SVector, Vector3};

use crate::beam_theory::{UniformBeam, clamped_free_beta_l};
use crate::config::{Config, MAX_SENSOR_DELAY_SAMPLES, MotorConfig};
use crate::estimation::position::{BeamPositionEstimator, EstimatorError};
use crate::frames;

/// The modes the observer follows in each plane.
pub const OBSERVED_MODES: usize = 3;
const STATES: usize = 2 * OBSERVED_MODES;

type State = SVector<f64, STATES>;
type Transition = SMatrix<f64, STATES, STATES>;

/// Why an observer could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ObserverError {
    #[error("beam observer: {0}")]
    Estimator(#[from] EstimatorError),
    #[error(
        "beam observer: the {what} must be positive and finite, got {value} (sensors and beam \
         of the configuration)"
    )]
    NotPositive { what: &'static str, value: f64 },
    #[error("beam observer: the Riccati equation of the {filter} filter did not converge")]
    Riccati { filter: &'static str },
}

/// What the observer reads at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObserverInput {
    /// Motor angles, beam side (rad), of this tick.
    pub encoder_rad: [f64; 2],
    /// The voltages applied since the last tick (V).
    pub voltage_v: [f64; 2],
    /// The coupling torques as read this tick (N m): those of `delay_samples` ticks ago.
    pub coupling_torque_nm: [f64; 2],
    /// Some(arc length) while the beam touches something there (m): see the module's docs.
    pub contact_arc_m: Option<f64>,
}

/// The observer's state at one tick: enough to evaluate any point with [`ModalShapes`].
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ObserverOutput {
    /// Modal coupling torques Gamma_ik (plane i, mode k) now (N m).
    pub modal_torque_nm: [[f64; OBSERVED_MODES]; 2],
    /// Their rates (N m/s).
    pub modal_torque_rate_nm_s: [[f64; OBSERVED_MODES]; 2],
    /// Some(arc length) while in contact: the deflection is then the pinned shape's.
    pub contact_arc_m: Option<f64>,
    /// The gravity-free coupling torques behind the pinned shape (N m; zero when free).
    pub contact_torque_nm: [f64; 2],
    /// Motor angles and rates (beam side), from the motor filters.
    pub motor_rad: [f64; 2],
    pub motor_rate_rad_s: [f64; 2],
    /// The latest torque innovations (measured minus predicted, N m) and their standard
    /// deviations in steady state: what the free beam's model cannot explain, a contact above
    /// all (zero in contact, where the filter stops).
    pub innovation_nm: [f64; 2],
    pub innovation_std_nm: [f64; 2],
    /// The state's uncertainty against its steady state's: the larger over the planes of the
    /// covariances' traces' ratio (1 in steady state; large just after a contact's end).
    pub uncertainty_ratio: f64,
    /// A sample was not finite: the observer kept its last state.
    pub fault: bool,
}

impl ObserverOutput {
    /// The innovations' chi-square over both planes (2 degrees of freedom).
    pub fn innovation_chi_square(&self) -> f64 {
        (0..2)
            .map(|i| {
                (self.innovation_nm[i] / self.innovation_std_nm[i].max(f64::MIN_POSITIVE)).powi(2)
            })
            .sum()
    }
}

/// A point of the observed beam.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ObservedPoint {
    /// Deflections along Y' and Z' (m) and their rates (m/s).
    pub deflection_m: [f64; 2],
    pub deflection_rate_m_s: [f64; 2],
    /// World position (m) and velocity (m/s).
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
}

/// The beam's mode shapes and static shapes: evaluates an [`ObserverOutput`] at any point.
/// Plain data (it is copied into the exploration task).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModalShapes {
    beam: UniformBeam,
    /// psi_k''(0) EI per mode (N m per unit modal amplitude).
    base_moment: [f64; OBSERVED_MODES],
    /// Distributed weight q = rho g (N/m).
    weight_n_per_m: f64,
    /// The first-mode estimator, for its foreshortening tables.
    first_mode: BeamPositionEstimator,
}

impl ModalShapes {
    pub fn new(config: &Config) -> Result<Self, ObserverError> {
        let beam = config.beam.uniform();
        let first_mode = BeamPositionEstimator::first_mode(&config.beam, 0.0)?;
        let mut base_moment = [0.0; OBSERVED_MODES];
        for (k, m) in base_moment.iter_mut().enumerate() {
            *m = beam.flexural_rigidity * beam.mode_shape(k + 1, 0.0).curvature;
        }
        Ok(Self {
            beam,
            base_moment,
            weight_n_per_m: beam.density * config.simulation.gravity_m_s2,
            first_mode,
        })
    }

    pub fn length_m(&self) -> f64 {
        self.beam.length
    }

    /// c_k(x) = psi_k(x) / (EI psi_k''(0)) (m per N m of modal torque).
    pub fn modal_coefficient(&self, mode: usize, x: f64) -> f64 {
        self.beam.mode_shape(mode + 1, x).value / self.base_moment[mode]
    }

    /// The cantilever's deflection at x per N m of base torque from a point load at a (m/(N m)):
    /// x^2 (3a - x) / (6 EI a) up to a, straight beyond.
    pub fn pinned_coefficient(&self, x: f64, a: f64) -> f64 {
        let ei = self.beam.flexural_rigidity;
        let a = a.clamp(1e-3, self.beam.length);
        if x <= a {
            x * x * (3.0 * a - x) / (6.0 * ei * a)
        } else {
            a * a / (3.0 * ei) + a / (2.0 * ei) * (x - a)
        }
    }

    /// The static sag under the beam's weight at x, for a horizontal beam (m, positive down).
    pub fn sag_m(&self, x: f64) -> f64 {
        self.beam.uniform_load_deflection(self.weight_n_per_m, x)
    }

    /// The weight's coupling torque Gamma_2 for a horizontal beam, q l^2 / 2 (N m).
    pub fn weight_torque_nm(&self) -> f64 {
        0.5 * self.weight_n_per_m * self.beam.length * self.beam.length
    }

    /// The share of a static point load's base torque that mode k carries, for a load at a.
    pub fn static_share(&self, mode: usize, a: f64) -> f64 {
        let l = self.beam.length;
        let a = a.clamp(1e-3, l);
        let bl = clamped_free_beta_l(mode + 1);
        -2.0 * self.beam.mode_shape(mode + 1, a).value / (bl * bl * a / l)
    }

    /// Deflections (w_1, w_2) at x and their rates, at attitude `attitude_rad` turning at
    /// `attitude_rate_rad_s`.
    pub fn deflection(
        &self,
        out: &ObserverOutput,
        x: f64,
        attitude_rad: f64,
        attitude_rate_rad_s: f64,
    ) -> ([f64; 2], [f64; 2]) {
        let (mut w, mut rate) = ([0.0; 2], [0.0; 2]);
        match out.contact_arc_m {
            Some(a) => {
                let c = self.pinned_coefficient(x, a);
                for i in 0..2 {
                    w[i] = -c * out.contact_torque_nm[i];
                }
            }
            None => {
                for k in 0..OBSERVED_MODES {
                    let c = self.modal_coefficient(k, x);
                    for i in 0..2 {
                        w[i] -= c * out.modal_torque_nm[i][k];
                        rate[i] -= c * out.modal_torque_rate_nm_s[i][k];
                    }
                }
            }
        }
        let (s2, c2) = attitude_rad.sin_cos();
        let sag = self.sag_m(x);
        w[1] -= sag * c2;
        rate[1] += sag * s2 * attitude_rate_rad_s;
        (w, rate)
    }

    /// The point at arc length x in the world, with its velocity; None for x off the beam or a
    /// state that is not finite.
    pub fn point(&self, out: &ObserverOutput, x: f64) -> Option<ObservedPoint> {
        let [t1, t2] = out.motor_rad;
        let [r1, r2] = out.motor_rate_rad_s;
        if !((0.0..=self.beam.length).contains(&x)
            && [t1, t2, r1, r2].iter().all(|v| v.is_finite()))
        {
            return None;
        }
        let (w, rate) = self.deflection(out, x, t2, r2);
        if !w.iter().chain(&rate).all(|v| v.is_finite()) {
            return None;
        }
        // Foreshortening as eq. (19)'s estimator computes it, the dynamic part taken in the
        // first mode's shape and gravity's as its mean slope (second-order terms).
        let [phi, phi2] = self.first_mode.shape_terms(x);
        let sag = -self.sag_m(x) * t2.cos();
        let (a1, a2) = if phi > 0.0 {
            (w[0] / phi, (w[1] - sag) / phi)
        } else {
            (0.0, 0.0)
        };
        let b = if x > 0.0 { sag / x } else { 0.0 };
        let u = 0.5 * ((a1 * a1 + a2 * a2) * phi2 + 2.0 * a2 * b * phi + b * b * x);
        let local = Vector3::new(x - u, w[0], w[1]);
        let r = frames::rotated_to_world(t1, t2);
        // dR/dt from the rates: R's derivative along each angle by a central difference.
        let h = 1e-6;
        let d1 = (frames::rotated_to_world(t1 + h, t2) - frames::rotated_to_world(t1 - h, t2))
            / (2.0 * h);
        let d2 = (frames::rotated_to_world(t1, t2 + h) - frames::rotated_to_world(t1, t2 - h))
            / (2.0 * h);
        let p = r * local;
        let v = (d1 * r1 + d2 * r2) * local + r * Vector3::new(0.0, rate[0], rate[1]);
        Some(ObservedPoint {
            deflection_m: w,
            deflection_rate_m_s: rate,
            position_m: [p.x, p.y, p.z],
            velocity_m_s: [v.x, v.y, v.z],
        })
    }
}

/// One mode's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
struct Mode {
    omega: f64,
    zeta: f64,
    residue: f64,
}

/// The motor filter of one axis: state (theta, omega), eq. (1) on the beam side.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
struct MotorFilter {
    transition: SMatrix<f64, 2, 2>,
    input: SVector<f64, 2>,
    gain: SVector<f64, 2>,
    /// The voltage that balances Coulomb friction (V).
    coulomb_v: f64,
    /// Below this rate the motor is taken as at rest (rad/s).
    rest_rate: f64,
    state: SVector<f64, 2>,
}

impl MotorFilter {
    fn new(motor: &MotorConfig, tick_s: f64, resolution_rad: f64) -> Result<Self, ObserverError> {
        positive("motor inertia", motor.rotor_inertia_kg_m2)?;
        positive("gear ratio", motor.gear_ratio)?;
        let damping = motor.viscous_friction_nm_s_per_rad / motor.rotor_inertia_kg_m2;
        // Beam-side acceleration per volt.
        let gain = motor.gain_nm_per_v / (motor.rotor_inertia_kg_m2 * motor.gear_ratio);
        let a = SMatrix::<f64, 2, 2>::new(0.0, 1.0, 0.0, -damping);
        let b = SVector::<f64, 2>::new(0.0, gain);
        let (transition, input) = zero_order_hold(&a, &b, tick_s);
        let friction_accel = gain * motor.coulomb_friction_v.abs();
        let q = input * input.transpose() / (gain * gain) * friction_accel * friction_accel;
        let c = SMatrix::<f64, 1, 2>::new(1.0, 0.0);
        let r = resolution_rad * resolution_rad / 12.0;
        let (gain_vector, _, _) = steady_state_gain(&transition, &c, &q, r, "motor")?;
        Ok(Self {
            transition,
            input,
            gain: gain_vector,
            coulomb_v: motor.coulomb_friction_v.abs(),
            rest_rate: 20.0 * resolution_rad / tick_s,
            state: SVector::zeros(),
        })
    }

    fn start_at(&mut self, angle: f64) {
        self.state = SVector::<f64, 2>::new(angle, 0.0);
    }

    fn step(&mut self, voltage: f64, encoder: f64) {
        let rate = self.state[1];
        // Coulomb friction: against the motion, or holding a motor at rest against a voltage
        // below it.
        let effective = if rate.abs() > self.rest_rate {
            voltage - self.coulomb_v * rate.signum()
        } else if voltage.abs() > self.coulomb_v {
            voltage - self.coulomb_v * voltage.signum()
        } else {
            0.0
        };
        let predicted = self.transition * self.state + self.input * effective;
        self.state = predicted + self.gain * (encoder - predicted[0]);
    }
}

/// The beam observer. See the module's docs.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BeamObserver {
    shapes: ModalShapes,
    modes: [Mode; OBSERVED_MODES],
    transition: Transition,
    /// The state's response to one tick at unit rate.
    input: State,
    /// Gamma = output . state.
    output: SMatrix<f64, 1, STATES>,
    gain: [State; 2],
    /// The innovation's standard deviation, per plane (N m): in steady state, and now.
    innovation_std: [f64; 2],
    innovation_std_now: [f64; 2],
    /// The process noise, the measurement's variance per plane, and the corrected state's
    /// covariance: in steady state, and of the lagged state now (a contact's end makes the
    /// state uncertain, and the filter's gain grows until the readings have settled it).
    process: Transition,
    measurement_variance: [f64; 2],
    steady: [Transition; 2],
    covariance: [Transition; 2],
    /// The latest innovations (N m).
    innovation: [f64; 2],
    delay: usize,
    tick_s: f64,
    /// The state of the tick the latest reading belongs to, per plane.
    lagged: [State; 2],
    /// And predicted to now.
    current: [State; 2],
    /// The rate inputs and attitudes of the last `delay + 1` ticks (a ring).
    history: [([f64; 2], f64); MAX_SENSOR_DELAY_SAMPLES + 1],
    ticks: usize,
    /// The running integrals of the Coriolis and centrifugal terms (rad/s).
    rate_offset: [f64; 2],
    last_encoder: [f64; 2],
    motors: [MotorFilter; 2],
    contact: Option<f64>,
    contact_torque: [f64; 2],
    last: ObserverOutput,
    started: bool,
}

impl BeamObserver {
    pub fn new(config: &Config) -> Result<Self, ObserverError> {
        let shapes = ModalShapes::new(config)?;
        let beam = config.beam.uniform();
        let tick_s = config.simulation.tick_s;
        positive("tick", tick_s)?;
        let encoder = config.sensors.encoder.resolution_rad;
        positive("encoder resolution", encoder)?;
        let ft = &config.sensors.force_torque;
        let mut modes = [Mode::default(); OBSERVED_MODES];
        for (k, m) in modes.iter_mut().enumerate() {
            m.omega = beam.natural_frequency(k + 1);
            m.residue = beam.coupling_residue(k + 1);
            m.zeta = if config.beam.damping.enabled {
                config.beam.damping.mode_damping_ratios[k]
            } else {
                0.0
            };
            positive("natural frequency", m.omega)?;
        }
        let mut a = Transition::zeros();
        let mut b = State::zeros();
        let mut output = SMatrix::<f64, 1, STATES>::zeros();
        for (k, m) in modes.iter().enumerate() {
            let (i, j) = (2 * k, 2 * k + 1);
            a[(i, j)] = m.omega;
            a[(j, i)] = -m.omega;
            a[(j, j)] = -2.0 * m.zeta * m.omega;
            b[i] = -1.0;
            output[i] = -m.residue;
            output[j] = -2.0 * m.zeta * m.residue;
        }
        let (transition, input) = zero_order_hold(&a, &b, tick_s);
        // The rate input's error: two quantised angles over one tick.
        let rate_variance = 2.0 * encoder * encoder / 12.0 / (tick_s * tick_s);
        let q = input * input.transpose() * rate_variance;
        let mut gain = [State::zeros(); 2];
        let mut innovation_std = [0.0; 2];
        let mut measurement_variance = [0.0; 2];
        let mut steady = [Transition::zeros(); 2];
        // Plane 1 reads -torque z', plane 2 torque y' (frames::coupling_torques).
        for (plane, axis) in [(0, 2), (1, 1)] {
            let white = if ft.noise_enabled {
                ft.torque_noise_std_nm[axis].powi(2) + ft.band_noise_std_nm.powi(2)
            } else {
                0.0
            };
            let r = white + ft.torque_resolution_nm[axis].powi(2) / 12.0;
            positive("torque noise variance", r)?;
            let (k, s, prior) = steady_state_gain(&transition, &output, &q, r, "beam")?;
            gain[plane] = k;
            innovation_std[plane] = s.sqrt();
            measurement_variance[plane] = r;
            // The corrected state's covariance in steady state, where the filter starts.
            steady[plane] = prior - k * (output * prior);
        }
        let motors = [
            MotorFilter::new(&config.motors.azimuth, tick_s, encoder)?,
            MotorFilter::new(&config.motors.attitude, tick_s, encoder)?,
        ];
        Ok(Self {
            shapes,
            modes,
            transition,
            input,
            output,
            gain,
            innovation_std,
            innovation_std_now: innovation_std,
            process: q,
            measurement_variance,
            steady,
            covariance: steady,
            innovation: [0.0; 2],
            delay: ft.delay_samples.min(MAX_SENSOR_DELAY_SAMPLES),
            tick_s,
            lagged: [State::zeros(); 2],
            current: [State::zeros(); 2],
            history: [([0.0; 2], 0.0); MAX_SENSOR_DELAY_SAMPLES + 1],
            ticks: 0,
            rate_offset: [0.0; 2],
            last_encoder: [0.0; 2],
            motors,
            contact: None,
            contact_torque: [0.0; 2],
            last: ObserverOutput::default(),
            started: false,
        })
    }

    pub fn shapes(&self) -> &ModalShapes {
        &self.shapes
    }

    /// The steady-state Kalman gains of the two planes (per unit of torque innovation).
    pub fn gains(&self) -> [[f64; STATES]; 2] {
        self.gain.map(|g| g.into())
    }

    /// The latest output.
    pub fn output(&self) -> &ObserverOutput {
        &self.last
    }

    /// Rest at `encoder_rad`, the beam still relative to the base.
    pub fn start_at(&mut self, encoder_rad: [f64; 2]) {
        self.covariance = self.steady;
        self.innovation_std_now = self.innovation_std;
        self.lagged = [State::zeros(); 2];
        self.current = [State::zeros(); 2];
        self.history = [([0.0; 2], encoder_rad[1]); MAX_SENSOR_DELAY_SAMPLES + 1];
        self.ticks = 0;
        self.rate_offset = [0.0; 2];
        self.last_encoder = encoder_rad;
        for (m, &angle) in self.motors.iter_mut().zip(&encoder_rad) {
            m.start_at(angle);
        }
        self.contact = None;
        self.started = true;
    }

    /// The point at x now (see [`ModalShapes::point`]).
    pub fn point(&self, x: f64) -> Option<ObservedPoint> {
        self.shapes.point(&self.last, x)
    }

    /// One tick. Allocation free.
    pub fn step(&mut self, input: &ObserverInput) -> ObserverOutput {
        let finite = input
            .encoder_rad
            .iter()
            .chain(&input.voltage_v)
            .chain(&input.coupling_torque_nm)
            .all(|v| v.is_finite())
            && input.contact_arc_m.is_none_or(f64::is_finite);
        if !finite {
            self.last.fault = true;
            return self.last;
        }
        if !self.started {
            self.start_at(input.encoder_rad);
        }
        let rates = self.frame_rates(input.encoder_rad);
        self.ticks += 1;
        let slot = self.ticks % self.history.len();
        self.history[slot] = (rates, input.encoder_rad[1]);
        for (axis, m) in self.motors.iter_mut().enumerate() {
            m.step(input.voltage_v[axis], input.encoder_rad[axis]);
        }
        // The reading belongs to tick `ticks - delay`; readings from before the first step (the
        // start, where the beam was taken at rest) correct nothing.
        let reading_tick = self.ticks.checked_sub(self.delay).filter(|&t| t >= 1);
        let gravity = self.shapes.weight_torque_nm();
        match (input.contact_arc_m, self.contact) {
            (Some(a), _) => {
                let attitude = reading_tick.map_or(input.encoder_rad[1], |t| self.attitude_at(t));
                self.contact_torque = [
                    input.coupling_torque_nm[0],
                    input.coupling_torque_nm[1] - gravity * attitude.cos(),
                ];
                self.contact = Some(a);
            }
            (None, Some(a)) => {
                self.release_from(a);
                self.contact = None;
            }
            (None, None) => {}
        }
        if self.contact.is_none() {
            for plane in 0..2 {
                let mut x = self.lagged[plane];
                if let Some(t) = reading_tick {
                    // Predict to the reading's tick, then correct with it.
                    x = self.transition * x + self.input * self.history_rate(t, plane);
                    let measured = if plane == 0 {
                        input.coupling_torque_nm[0]
                    } else {
                        input.coupling_torque_nm[1] - gravity * self.attitude_at(t).cos()
                    };
                    // The time-varying filter (it stays at the steady-state gain until a
                    // contact's end inflates the covariance).
                    let f = &self.transition;
                    let prior = f * self.covariance[plane] * f.transpose() + self.process;
                    let ph = prior * self.output.transpose();
                    let s = (self.output * ph)[0] + self.measurement_variance[plane];
                    let k = ph / s;
                    let innovation = measured - (self.output * x)[0];
                    self.innovation[plane] = innovation;
                    self.innovation_std_now[plane] = s.sqrt();
                    x += k * innovation;
                    let posterior = prior - k * ph.transpose();
                    self.covariance[plane] = 0.5 * (posterior + posterior.transpose());
                    self.lagged[plane] = x;
                }
                // And on to now with the rates measured since.
                let from = reading_tick.map_or(1, |t| t + 1);
                for t in from..=self.ticks {
                    x = self.transition * x + self.input * self.history_rate(t, plane);
                }
                self.current[plane] = x;
            }
        }
        self.last = self.output_now(rates);
        self.last
    }

    fn history_rate(&self, tick: usize, plane: usize) -> f64 {
        self.history[tick % self.history.len()].0[plane]
    }

    fn attitude_at(&self, tick: usize) -> f64 {
        self.history[tick % self.history.len()].1
    }

    /// The frame's rates over the last tick (rad/s): the encoders' increments, the attitude's
    /// cosine on the azimuth, and the integrals of the Coriolis and centrifugal accelerations.
    fn frame_rates(&mut self, encoder: [f64; 2]) -> [f64; 2] {
        let dt = self.tick_s;
        let d1 = encoder[0] - self.last_encoder[0];
        let d2 = encoder[1] - self.last_encoder[1];
        let (s2, c2) = (0.5 * (encoder[1] + self.last_encoder[1])).sin_cos();
        self.last_encoder = encoder;
        let azimuth_rate = d1 / dt;
        self.rate_offset[0] -= azimuth_rate * s2 * d2;
        self.rate_offset[1] += azimuth_rate * azimuth_rate * s2 * c2 * dt;
        // A constant rate bends nothing: move a large offset out of the input and out of the
        // states' response to it (the response to a constant rate rho is delta = -2 zeta rho /
        // omega, v = rho / omega, exactly).
        for plane in 0..2 {
            let offset = self.rate_offset[plane];
            if offset.abs() > 1.0 {
                self.rate_offset[plane] = 0.0;
                for t in self.history.iter_mut() {
                    t.0[plane] -= offset;
                }
                for states in [&mut self.lagged[plane], &mut self.current[plane]] {
                    for (k, m) in self.modes.iter().enumerate() {
                        states[2 * k] += 2.0 * m.zeta * offset / m.omega;
                        states[2 * k + 1] -= offset / m.omega;
                    }
                }
            }
        }
        [
            c2 * d1 / dt + self.rate_offset[0],
            d2 / dt + self.rate_offset[1],
        ]
    }

    /// Restart the modes from the pinned shape at `a`, at rest relative to the base.
    fn release_from(&mut self, a: f64) {
        let rate = self.history[self.ticks % self.history.len()].0;
        for plane in 0..2 {
            let mut x = State::zeros();
            for (k, m) in self.modes.iter().enumerate() {
                let torque = self.contact_torque[plane] * self.shapes.static_share(k, a);
                // Gamma_k = r (-delta - 2 zeta v) and Gamma_k' = 0 with the frame's rate rho:
                // omega v (1 - 4 zeta^2) = rho + 2 zeta omega delta.
                // With delta = -g - 2 zeta v (g = Gamma_k / r): v = (rho - 2 zeta omega g) / omega.
                let (z, w) = (m.zeta, m.omega);
                let g = torque / m.residue;
                let v = (rate[plane] - 2.0 * z * w * g) / w;
                x[2 * k] = -g - 2.0 * z * v;
                x[2 * k + 1] = v;
            }
            self.current[plane] = x;
            self.lagged[plane] = x;
            // How the contact left the modes is known only to within its own torque: each
            // mode's states as uncertain as the whole torque would make them.
            let spread = 3.0
                * self.contact_torque[plane]
                    .abs()
                    .max(self.innovation_std[plane]);
            let mut p = self.steady[plane];
            for (k, m) in self.modes.iter().enumerate() {
                let variance = (spread / m.residue).powi(2);
                p[(2 * k, 2 * k)] += variance;
                p[(2 * k + 1, 2 * k + 1)] += variance;
            }
            self.covariance[plane] = p;
        }
    }

    fn output_now(&self, rates: [f64; 2]) -> ObserverOutput {
        let mut out = ObserverOutput {
            contact_arc_m: self.contact,
            contact_torque_nm: if self.contact.is_some() {
                self.contact_torque
            } else {
                [0.0; 2]
            },
            motor_rad: [self.motors[0].state[0], self.motors[1].state[0]],
            motor_rate_rad_s: [self.motors[0].state[1], self.motors[1].state[1]],
            innovation_nm: if self.contact.is_some() {
                [0.0; 2]
            } else {
                self.innovation
            },
            innovation_std_nm: self.innovation_std_now,
            uncertainty_ratio: (0..2)
                .map(|i| self.covariance[i].trace() / self.steady[i].trace())
                .fold(0.0, f64::max),
            ..Default::default()
        };
        for plane in 0..2 {
            let x = &self.current[plane];
            for (k, m) in self.modes.iter().enumerate() {
                let (delta, v) = (x[2 * k], x[2 * k + 1]);
                let (z, w) = (m.zeta, m.omega);
                out.modal_torque_nm[plane][k] = m.residue * (-delta - 2.0 * z * v);
                let delta_rate = w * v - rates[plane];
                let v_rate = -w * delta - 2.0 * z * w * v;
                out.modal_torque_rate_nm_s[plane][k] = m.residue * (-delta_rate - 2.0 * z * v_rate);
            }
        }
        out
    }
}

fn positive(what: &'static str, value: f64) -> Result<(), ObserverError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ObserverError::NotPositive { what, value })
    }
}

/// The exact zero-order-hold discretisation of x' = A x + b u over `dt`, from the exponential
/// of the augmented matrix [[A, b], [0, 0]].
fn zero_order_hold<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    dt: f64,
) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
    // The augmented matrix has N + 1 rows; nalgebra's static sizes cannot add one to a const
    // generic, so the exponential is taken on a dynamic matrix (at construction only).
    let mut m = nalgebra::DMatrix::<f64>::zeros(N + 1, N + 1);
    for i in 0..N {
        for j in 0..N {
            m[(i, j)] = a[(i, j)] * dt;
        }
        m[(i, N)] = b[i] * dt;
    }
    let e = m.exp();
    let transition = SMatrix::<f64, N, N>::from_fn(|i, j| e[(i, j)]);
    let input = SVector::<f64, N>::from_fn(|i, _| e[(i, N)]);
    (transition, input)
}

/// The steady-state Kalman gain (on the predicted state), the innovation's variance H P H' + r
/// and the predicted state's covariance P, of x+ = F x + w, y = H x + v with
/// cov(w) = Q, var(v) = r, by the structure-preserving doubling algorithm on the filter's
/// discrete Riccati equation P = F P (I + H' H P / r)^-1 F' + Q (nalgebra has no Riccati
/// solver; doubling converges quadratically, in some tens of iterations where the plain
/// recursion on these lightly damped modes would take tens of thousands).
pub(crate) fn steady_state_gain<const N: usize>(
    f: &SMatrix<f64, N, N>,
    h: &SMatrix<f64, 1, N>,
    q: &SMatrix<f64, N, N>,
    r: f64,
    filter: &'static str,
) -> Result<(SVector<f64, N>, f64, SMatrix<f64, N, N>), ObserverError> {
    let identity = SMatrix::<f64, N, N>::identity();
    let mut a = f.transpose();
    let mut g = h.transpose() * h / r;
    let mut p = *q;
    for _ in 0..100 {
        let w = (identity + g * p)
            .try_inverse()
            .ok_or(ObserverError::Riccati { filter })?;
        let a_next = a * w * a;
        let g_next = g + a * w * g * a.transpose();
        let p_next = p + a.transpose() * p * w * a;
        let change = (p_next - p).norm();
        a = a_next;
        g = g_next;
        p = p_next;
        if change <= 1e-13 * p.norm() {
            let s = (h * p * h.transpose())[0] + r;
            let k = p * h.transpose() / s;
            return if k.iter().all(|v| v.is_finite()) && s.is_finite() {
                Ok((k, s, p))
            } else {
                Err(ObserverError::Riccati { filter })
            };
        }
    }
    Err(ObserverError::Riccati { filter })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::JointMove;

    fn quiet() -> Config {
        let mut c = Config::default();
        c.sensors.force_torque.noise_enabled = false;
        c
    }

    #[test]
    fn the_doubling_gain_is_the_riccati_recursions_fixed_point() {
        // The motor filter's two states: iterate the plain recursion to its fixed point and
        // compare.
        let c = Config::default();
        let m = MotorFilter::new(&c.motors.azimuth, 1e-3, 7e-5).unwrap();
        let h = SMatrix::<f64, 1, 2>::new(1.0, 0.0);
        let motor = &c.motors.azimuth;
        let accel = motor.gain_nm_per_v / (motor.rotor_inertia_kg_m2 * motor.gear_ratio);
        let q = m.input * m.input.transpose() / (accel * accel)
            * (accel * motor.coulomb_friction_v).powi(2);
        let r = 7e-5_f64.powi(2) / 12.0;
        let mut p = q;
        for _ in 0..200_000 {
            let s = (h * p * h.transpose())[0] + r;
            let posterior = p - p * h.transpose() * h * p / s;
            p = m.transition * posterior * m.transition.transpose() + q;
        }
        let k = p * h.transpose() / ((h * p * h.transpose())[0] + r);
        assert!((k - m.gain).norm() < 1e-9 * k.norm(), "{k} vs {}", m.gain);
    }

    #[test]
    fn the_modes_share_a_point_loads_torque_as_its_static_deflection() {
        // sum_k c_k(x) share_k(a) is the modal series of the pinned shape's coefficient; three
        // modes carry it within a few per cent at the contact point.
        let shapes = ModalShapes::new(&Config::default()).unwrap();
        let l = shapes.length_m();
        for a in [0.4 * l, 0.7 * l, l] {
            let series: f64 = (0..OBSERVED_MODES)
                .map(|k| shapes.modal_coefficient(k, a) * shapes.static_share(k, a))
                .sum();
            let exact = shapes.pinned_coefficient(a, a);
            assert!(
                (series - exact).abs() < 0.03 * exact,
                "a {a}: {series} vs {exact}"
            );
        }
        // The shares of a load at the tip: 1.138, -0.182, 0.065 (4 / (beta l)^2, alternating).
        let share: Vec<f64> = (0..3).map(|k| shapes.static_share(k, l)).collect();
        for (k, s) in share.iter().enumerate() {
            let bl = clamped_free_beta_l(k + 1);
            let expected = 4.0 / (bl * bl) * if k % 2 == 0 { 1.0 } else { -1.0 };
            assert!((s - expected).abs() < 1e-9, "mode {k}: {s}");
        }
    }

    /// Drive the observer along a move, reading `torque(k)` at tick k.
    fn drive(
        config: &Config,
        encoder: &[[f64; 2]],
        torque: impl Fn(usize) -> [f64; 2],
    ) -> Vec<ObserverOutput> {
        let mut o = BeamObserver::new(config).unwrap();
        (0..encoder.len())
            .map(|k| {
                o.step(&ObserverInput {
                    encoder_rad: encoder[k],
                    coupling_torque_nm: torque(k),
                    ..Default::default()
                })
            })
            .collect()
    }

    fn combined_move(ticks: usize) -> Vec<[f64; 2]> {
        let m = JointMove::new([0.0, 0.0], [0.8, 0.6], 1.2, 0.1).unwrap();
        (0..ticks)
            .map(|k| {
                let s = m.sample(k as f64 * 1e-3);
                // The encoders' quantisation.
                [s[0].position, s[1].position].map(|p| (p / 7e-5).round() * 7e-5)
            })
            .collect()
    }

    #[test]
    fn a_late_reading_corrects_the_state_of_its_own_tick() {
        // Torques read three ticks late: the late filter's corrected state at each reading's
        // tick is the prompt filter's at that tick, and its estimate now is that state carried
        // on by the rates measured since (no reading is lost, none is applied to the wrong
        // tick).
        let encoder = combined_move(2000);
        let torque = |k: usize| {
            let t = k as f64 * 1e-3;
            [0.004 * (9.0 * t).sin(), 0.05 + 0.003 * (40.0 * t).cos()]
        };
        let mut late_config = quiet();
        late_config.sensors.force_torque.delay_samples = 3;
        let mut prompt = BeamObserver::new(&quiet()).unwrap();
        let mut late = BeamObserver::new(&late_config).unwrap();
        let mut corrected = Vec::new();
        for (k, &angles) in encoder.iter().enumerate() {
            let input = |coupling_torque_nm| ObserverInput {
                encoder_rad: angles,
                coupling_torque_nm,
                ..Default::default()
            };
            prompt.step(&input(torque(k)));
            corrected.push(prompt.lagged);
            late.step(&input(torque(k.saturating_sub(3))));
            if k >= 3 {
                for plane in 0..2 {
                    let (a, b) = (corrected[k - 3][plane], late.lagged[plane]);
                    assert!(
                        (a - b).norm() < 1e-12 * a.norm().max(1e-9),
                        "tick {k}: {a} {b}"
                    );
                    let mut now = b;
                    for t in late.ticks - 2..=late.ticks {
                        now = late.transition * now + late.input * late.history_rate(t, plane);
                    }
                    assert!((now - late.current[plane]).norm() < 1e-15 + 1e-12 * now.norm());
                }
            }
        }
    }

    #[test]
    fn a_steady_turn_bends_the_beam_by_its_centrifugal_load() {
        // Turning at a constant rate with the beam raised, the frame's centrifugal acceleration
        // x Omega^2 sin cos loads the beam: its modes' static torques sum to J Omega^2 sin cos
        // with J = sum_k J_k (0.9986 of rho l^3 / 3 for three modes). Read with no torque
        // information (a sensor too noisy to correct anything), the model alone must give it.
        let mut c = Config::default();
        c.sensors.force_torque.torque_noise_std_nm = [1e3; 3];
        let (rate, attitude) = (1.5_f64, 0.4_f64);
        let ticks = 60_000;
        // Spun up smoothly over 3 s (a jump in rate would ring for a minute at zeta 0.009).
        let mut angle = 0.0;
        let encoder: Vec<[f64; 2]> = (0..ticks)
            .map(|k| {
                let t = (k as f64 * 1e-3 / 3.0).min(1.0);
                angle += rate * 0.5 * (1.0 - (std::f64::consts::PI * t).cos()) * 1e-3;
                [angle, attitude]
            })
            .collect();
        let out = drive(&c, &encoder, |_| [0.0, 0.0]);
        let beam = c.beam.uniform();
        let inertia: f64 = (1..=3).map(|k| beam.rotational_modal_inertia(k)).sum();
        let expected = inertia * rate * rate * attitude.sin() * attitude.cos();
        let last = out.last().unwrap();
        let total: f64 = last.modal_torque_nm[1].iter().sum();
        assert!(
            (total - expected).abs() < 0.01 * expected,
            "{total} vs {expected}"
        );
        assert!(last.modal_torque_nm[0].iter().sum::<f64>().abs() < 1e-3 * expected);
    }

    #[test]
    fn in_contact_the_beam_is_the_pinned_cantilever_and_the_release_keeps_its_shape() {
        let c = quiet();
        let shapes = ModalShapes::new(&c).unwrap();
        let mut o = BeamObserver::new(&c).unwrap();
        let (a, gamma) = (0.7, 0.01);
        let mut out = ObserverOutput::default();
        for _ in 0..50 {
            out = o.step(&ObserverInput {
                coupling_torque_nm: [gamma, shapes.weight_torque_nm()],
                contact_arc_m: Some(a),
                ..Default::default()
            });
        }
        let ei = c.beam.flexural_rigidity();
        let (w, _) = shapes.deflection(&out, a, 0.0, 0.0);
        assert!((w[0] + gamma * a * a / (3.0 * ei)).abs() < 1e-12);
        assert!((w[1] + shapes.sag_m(a)).abs() < 1e-12);
        // Released at rest: the modes start from the pinned shape (three modes of it).
        let released = o.step(&ObserverInput {
            coupling_torque_nm: [gamma, shapes.weight_torque_nm()],
            ..Default::default()
        });
        let (free, _) = shapes.deflection(&released, a, 0.0, 0.0);
        assert!(
            (free[0] - w[0]).abs() < 0.03 * w[0].abs(),
            "{free:?} vs {w:?}"
        );
    }

    #[test]
    fn a_sample_that_is_not_finite_is_a_fault_and_the_state_is_kept() {
        let mut o = BeamObserver::new(&quiet()).unwrap();
        let good = o.step(&ObserverInput {
            coupling_torque_nm: [0.001, 0.0],
            ..Default::default()
        });
        let bad = o.step(&ObserverInput {
            coupling_torque_nm: [f64::NAN, 0.0],
            ..Default::default()
        });
        assert!(bad.fault && !good.fault);
        assert_eq!(bad.modal_torque_nm, good.modal_torque_nm);
        let mut c = quiet();
        c.sensors.encoder.resolution_rad = 0.0;
        assert!(matches!(
            BeamObserver::new(&c),
            Err(ObserverError::NotPositive {
                what: "encoder resolution",
                ..
            })
        ));
    }
}
