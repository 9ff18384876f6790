//! Fault injection: a `Hardware` wrapper that, from a given tick on (counted in reads), makes
//! the sensors or the tick misbehave. For the safety tests and for drills on the twin
//! (`antenna run --inject KIND@TICK`).

use super::clock::SimulatedClock;
use antenna_core::hardware::{Hardware, HardwareError, MotorCommand, SensorFrame};

/// What to inject.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Injection {
    /// Encoder 0 reads NaN.
    NonFinite,
    /// The read fails (stale or lost data).
    Stale,
    /// The azimuth's upper limit switch closes.
    LimitSwitch,
    /// The force/torque sensor reports a channel at the end of its range.
    WrenchRange,
    /// The read panics.
    Panic,
    /// The read takes this long (ns), once.
    Stall(u64),
}

impl Injection {
    /// `non_finite`, `stale`, `limit_switch`, `wrench_range`, `panic` or `stall_us=N`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "non_finite" => Self::NonFinite,
            "stale" => Self::Stale,
            "limit_switch" => Self::LimitSwitch,
            "wrench_range" => Self::WrenchRange,
            "panic" => Self::Panic,
            _ => Self::Stall(
                s.strip_prefix("stall_us=")?
                    .parse::<u64>()
                    .ok()?
                    .checked_mul(1_000)?,
            ),
        })
    }
}

/// The wrapper.
#[derive(Debug)]
pub struct FaultInjector<H> {
    pub inner: H,
    injection: Injection,
    at_read: u64,
    reads: u64,
    clock: Option<SimulatedClock>,
}

impl<H: Hardware> FaultInjector<H> {
    /// Inject from the `at_read`-th read (0 first). A stall spends simulated time on `clock`
    /// when given, else busy-waits.
    pub fn new(
        inner: H,
        injection: Injection,
        at_read: u64,
        clock: Option<SimulatedClock>,
    ) -> Self {
        Self {
            inner,
            injection,
            at_read,
            reads: 0,
            clock,
        }
    }
}

impl<H: Hardware> Hardware for FaultInjector<H> {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        let k = self.reads;
        self.reads += 1;
        let mut frame = self.inner.read_sensors()?;
        if k < self.at_read {
            return Ok(frame);
        }
        match self.injection {
            Injection::NonFinite => frame.encoder_rad[0] = f64::NAN,
            Injection::Stale => {
                return Err(HardwareError::Injected { read: k });
            }
            Injection::LimitSwitch => frame.limit_switches.azimuth_max = true,
            Injection::WrenchRange => frame.wrench_saturated = true,
            Injection::Panic => panic!("injected panic at read {k}"),
            Injection::Stall(ns) if k == self.at_read => match &self.clock {
                Some(c) => c.spend(ns),
                None => {
                    let start = std::time::Instant::now();
                    while (start.elapsed().as_nanos() as u64) < ns {
                        std::hint::spin_loop();
                    }
                }
            },
            Injection::Stall(_) => {}
        }
        Ok(frame)
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        self.inner.write_command(command)
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        self.inner.stop_motors()
    }
    fn tick_s(&self) -> f64 {
        self.inner.tick_s()
    }
}
