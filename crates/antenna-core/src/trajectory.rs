//! Smooth point-to-point references with analytic derivatives.
//!
//! The feedforward Q(s) = 1 + s^2 / omega_1^2 of the outer loop needs the reference's second
//! derivative, so references must be smooth well beyond that: the profile here is the
//! degree-9 polynomial whose first four derivatives vanish at both ends,
//! s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9.

/// A move from `start` to `end` in `duration` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointToPoint {
    start: f64,
    end: f64,
    duration: f64,
}

/// Value and first four time derivatives of a reference.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferenceSample {
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
    pub jerk: f64,
    pub snap: f64,
}

/// Why a move was refused, with the values that were.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    #[error("point-to-point move: start and end must be finite, got {start} and {end}")]
    NonFiniteEnds { start: f64, end: f64 },
    #[error("point-to-point move: duration must be positive, got {duration}")]
    Duration { duration: f64 },
    #[error("point-to-point move: start time must be finite, got {start_time_s}")]
    StartTime { start_time_s: f64 },
}

impl PointToPoint {
    pub fn new(start: f64, end: f64, duration: f64) -> Result<Self, TrajectoryError> {
        if !(start.is_finite() && end.is_finite()) {
            return Err(TrajectoryError::NonFiniteEnds { start, end });
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(TrajectoryError::Duration { duration });
        }
        Ok(Self {
            start,
            end,
            duration,
        })
    }

    /// The reference at time t (s) from the start; constant before and after the move.
    pub fn sample(&self, t: f64) -> ReferenceSample {
        let d = self.end - self.start;
        if t <= 0.0 {
            return ReferenceSample {
                position: self.start,
                ..Default::default()
            };
        }
        if t >= self.duration {
            return ReferenceSample {
                position: self.end,
                ..Default::default()
            };
        }
        let tau = t / self.duration;
        let t2 = tau * tau;
        let t3 = t2 * tau;
        let t4 = t3 * tau;
        let t5 = t4 * tau;
        let (t6, t7, t8, t9) = (t5 * tau, t5 * t2, t5 * t3, t5 * t4);
        let s = 126.0 * t5 - 420.0 * t6 + 540.0 * t7 - 315.0 * t8 + 70.0 * t9;
        let s1 = 630.0 * t4 - 2520.0 * t5 + 3780.0 * t6 - 2520.0 * t7 + 630.0 * t8;
        let s2 = 2520.0 * t3 - 12600.0 * t4 + 22680.0 * t5 - 17640.0 * t6 + 5040.0 * t7;
        let s3 = 7560.0 * t2 - 50400.0 * t3 + 113400.0 * t4 - 105840.0 * t5 + 35280.0 * t6;
        let s4 = 15120.0 * tau - 151200.0 * t2 + 453600.0 * t3 - 529200.0 * t4 + 211680.0 * t5;
        let dt = self.duration;
        ReferenceSample {
            position: self.start + d * s,
            velocity: d * s1 / dt,
            acceleration: d * s2 / (dt * dt),
            jerk: d * s3 / dt.powi(3),
            snap: d * s4 / dt.powi(4),
        }
    }
}

/// A tip move of both axes (azimuth phi1, attitude phi2) from `start` to `end`, taking
/// `duration` seconds from `start_time_s`; an axis whose start and end agree stays put.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMove {
    axes: [PointToPoint; 2],
    start_time_s: f64,
}

impl JointMove {
    pub fn new(
        start: [f64; 2],
        end: [f64; 2],
        duration: f64,
        start_time_s: f64,
    ) -> Result<Self, TrajectoryError> {
        if !start_time_s.is_finite() {
            return Err(TrajectoryError::StartTime { start_time_s });
        }
        Ok(Self {
            axes: [
                PointToPoint::new(start[0], end[0], duration)?,
                PointToPoint::new(start[1], end[1], duration)?,
            ],
            start_time_s,
        })
    }

    pub fn end_time_s(&self) -> f64 {
        self.start_time_s + self.axes[0].duration
    }

    pub fn sample(&self, t: f64) -> [ReferenceSample; 2] {
        let local = t - self.start_time_s;
        [self.axes[0].sample(local), self.axes[1].sample(local)]
    }

    /// The reference at the ticks k = 0..ticks (t = k tick_s).
    pub fn references(&self, ticks: usize, tick_s: f64) -> Vec<[ReferenceSample; 2]> {
        (0..ticks).map(|k| self.sample(k as f64 * tick_s)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_are_consistent_and_vanish_at_the_ends() {
        let m = PointToPoint::new(0.1, 0.9, 1.2).unwrap();
        let h = 1e-6;
        for k in 1..100 {
            let t = 1.2 * k as f64 / 100.0;
            let (a, b, c) = (m.sample(t - h), m.sample(t), m.sample(t + h));
            assert!(((c.position - a.position) / (2.0 * h) - b.velocity).abs() < 1e-6);
            assert!(((c.velocity - a.velocity) / (2.0 * h) - b.acceleration).abs() < 1e-5);
            assert!(((c.acceleration - a.acceleration) / (2.0 * h) - b.jerk).abs() < 1e-4);
            assert!(((c.jerk - a.jerk) / (2.0 * h) - b.snap).abs() < 1e-2);
        }
        for t in [0.0, 1.2] {
            let s = m.sample(t);
            assert!(s.velocity.abs() + s.acceleration.abs() + s.jerk.abs() + s.snap.abs() < 1e-9);
        }
        assert!(
            (m.sample(0.6).position - 0.5).abs() < 1e-12,
            "symmetric about the middle"
        );
        assert_eq!(
            PointToPoint::new(0.0, 1.0, 0.0),
            Err(TrajectoryError::Duration { duration: 0.0 })
        );
    }
}
