//! A hostile Net F/T and a board that stops reading, against the robot backend under the
//! runner (a fake board on a pseudo-terminal, a fake Net F/T on loopback, paced at 1 kHz): each
//! ends in its fault within the stale time, with zero volts the last command the board got, or,
//! when the board cannot get it, a report that says the motors were not stopped.
//!
//! The fakes run on wall time, so the bounds here are in ticks and generous: a tick is never
//! shorter than its period, so a fault due after the stale time comes within that many ticks
//! (fewer on a slow machine, never more), plus the ticks the fake takes to see the switch.

mod fakes;
mod pty;

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use antenna_core::engine::Engine;
use antenna_core::hardware::{Device, HardwareError};
use antenna_hw::drivers::serial_board::BoardCommand;
use antenna_hw::robot::SerialNetFtHardware;
use antenna_hw::runtime::{
    MonotonicClock, RunReport, RunnerConfig, SafetyFault, SafetyMonitor, TimingStats, observe_fn,
    run,
};
use fakes::{Rig, Sensor, rig};

/// The stale time of these runs: long beside a busy machine's scheduling delays of the fakes
/// (with both cores kept busy one was starved for 52 ms, before it had turned).
const STALE_S: f64 = 0.15;
const STALE_TICKS: u64 = 150;
/// The tick at which the fakes turn bad.
const SWITCH: u64 = 200;
/// Ticks a fake may take to see the switch, and the bad data to reach the driver.
const SLACK: u64 = 20;

/// One run at a time: each paces 1 kHz with two fakes, on a machine of two cores.
static SERIAL: Mutex<()> = Mutex::new(());

/// What a run on the rig gave.
struct Ran {
    report: RunReport,
    hw: SerialNetFtHardware,
    /// Every command the board decoded, in order.
    commands: Vec<BoardCommand>,
    /// Good records the fake sensor sent (a restart's and a flood's included).
    good_records: u64,
    /// The first tick at which a fake had turned (None: none did).
    turned_tick: Option<u64>,
}

fn run_on(rig: Rig) -> Ran {
    let mut hw = SerialNetFtHardware::open(&rig.config).unwrap();
    let mut engine = Engine::holding(&rig.config).unwrap();
    let (switch, turned) = (rig.switch.clone(), rig.turned.clone());
    let mut turned_tick = None;
    let report = run(
        &mut hw,
        &mut engine,
        &mut MonotonicClock,
        &RunnerConfig {
            period_ns: 1_000_000,
            // A hang detector: every scenario faults long before.
            max_ticks: Some(SWITCH + 2_000),
            max_overruns: 100_000,
        },
        &SafetyMonitor::new(&rig.config),
        &TimingStats::new(),
        &AtomicBool::new(false),
        (),
        observe_fn(|t| {
            if t.info.index == SWITCH {
                switch.store(true, Ordering::Relaxed);
            }
            if turned_tick.is_none() && turned.load(Ordering::Relaxed) {
                turned_tick = Some(t.info.index);
            }
        }),
    );
    rig.done.store(true, Ordering::Relaxed);
    let commands = rig.board.join().unwrap();
    let good_records = rig.sensor.join().unwrap();
    Ran {
        report,
        hw,
        commands,
        good_records,
        turned_tick,
    }
}

/// The run's fault came after the switch, within the stale time (and the slack) of the tick at
/// which the fake had turned: on a loaded machine a fake's thread may see the switch late.
fn fault_within(ran: &Ran, ticks: u64) -> &HardwareError {
    let tick = ran.report.fault_tick.expect("a fault");
    let turned = ran.turned_tick.unwrap_or(SWITCH).max(SWITCH);
    assert!(
        (SWITCH..=turned + ticks + SLACK).contains(&tick),
        "fault at tick {tick} (the fake turned by tick {turned}): {:?}",
        ran.report.fault
    );
    match &ran.report.fault {
        Some(SafetyFault::Hardware(e)) => e,
        f => panic!("not the device's fault: {f:?}"),
    }
}

/// The last command the board got is zero volts, the motors disabled, and the run says so.
fn motors_at_zero(ran: &Ran) {
    let last = ran.commands.last().expect("the board got commands");
    assert_eq!((last.voltage_mv, last.enabled), ([0, 0], false));
    assert!(ran.report.motors_stopped && ran.report.stop_error.is_none());
}

fn stale_force_torque(ran: &Ran) {
    let e = fault_within(ran, STALE_TICKS);
    assert!(
        matches!(
            e,
            HardwareError::Stale {
                device: Device::ForceTorque,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("nothing new"), "{e}");
    let c = ran.hw.netft_counts();
    assert!(
        c.received <= ran.good_records,
        "only good records were data: {c:?}, {} sent",
        ran.good_records
    );
}

#[test]
fn a_net_ft_sending_only_garbage_goes_stale_and_cuts_the_motors() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig_of(Sensor::Garbage, false));
    stale_force_torque(&ran);
    let c = ran.hw.netft_counts();
    assert!(c.malformed() + c.out_of_sequence > 0, "{c:?}");
    motors_at_zero(&ran);
}

#[test]
fn a_net_ft_sending_only_short_packets_goes_stale_and_cuts_the_motors() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig_of(Sensor::Short, false));
    stale_force_torque(&ran);
    assert!(ran.hw.netft_counts().short > 0);
    motors_at_zero(&ran);
}

#[test]
fn a_net_ft_sending_only_duplicates_goes_stale_and_cuts_the_motors() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig_of(Sensor::Duplicates, false));
    stale_force_torque(&ran);
    assert!(ran.hw.netft_counts().duplicated > 0);
    motors_at_zero(&ran);
}

#[test]
fn an_over_range_torque_after_a_sequence_restart_cuts_the_motors_within_a_few_ticks() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig_of(Sensor::RestartOverRange, false));
    let tick = ran.report.fault_tick.expect("a fault");
    // Three records of the new epoch, each a millisecond apart, then the tick that reads it.
    assert!(
        (SWITCH..=SWITCH + 3 + SLACK).contains(&tick),
        "fault at tick {tick}"
    );
    assert_eq!(ran.report.fault, Some(SafetyFault::WrenchRange));
    let c = ran.hw.netft_counts();
    assert_eq!((c.restarts, c.late), (1, 0), "{c:?}");
    motors_at_zero(&ran);
}

#[test]
fn a_flood_of_valid_records_is_read_a_bounded_amount_a_tick_and_faults() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig_of(Sensor::Flood, false));
    // A flood is a queue that never empties for the stale time. A starved fake thread pauses
    // its flood and the queue empties, which starts the time again: when the flood comes is
    // the scheduler's, so the fault is timed by its own age, not by ticks from the switch.
    let e = fault_within(&ran, 2_000 - SLACK);
    assert!(
        matches!(
            e,
            HardwareError::Flooded {
                device: Device::ForceTorque,
                per_tick: 32,
                age_s,
                limit_s,
            } if *age_s >= *limit_s && (*limit_s - STALE_S).abs() < 1e-12
        ),
        "{e}"
    );
    let c = ran.hw.netft_counts();
    assert_eq!(c.max_per_poll, 32, "the bound, and no more, a tick: {c:?}");
    assert!(c.polls_at_bound > 0, "{c:?}");
    motors_at_zero(&ran);
}

#[test]
fn a_board_that_stops_reading_faults_and_the_run_does_not_claim_the_motors_stopped() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let ran = run_on(rig_of(Sensor::Good, true));
    // Three commands dropped, one a tick, past the two allowed.
    let e = fault_within(&ran, 4);
    assert!(
        matches!(
            e,
            HardwareError::CommandsDropped {
                device: Device::MotorBoard,
                dropped: 3,
                window: 64,
                allowed: 2
            }
        ),
        "{e}"
    );
    assert!(!ran.report.motors_stopped);
    assert!(
        matches!(
            ran.report.stop_error,
            Some(HardwareError::StopUnconfirmed {
                device: Device::MotorBoard,
                ..
            })
        ),
        "{:?}",
        ran.report.stop_error
    );
    let c = ran.hw.board_counts();
    assert_eq!(
        c.commands_dropped, 4,
        "three, then the last that never left: {c:?}"
    );
    // What the board did get: every command counted sent, and no stop, as the run says.
    assert_eq!(ran.commands.len() as u64, c.commands_sent, "{c:?}");
    assert!(ran.commands.iter().all(|c| c.enabled));
}

/// The good run's stale time: it times nothing, so no starved fake may fault it.
const GOOD_RUN_STALE_S: f64 = 1.0;

#[test]
fn a_good_run_ends_with_the_stop_confirmed_and_every_record_data() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let rig = rig(Sensor::Good, false, GOOD_RUN_STALE_S);
    let ran = {
        let mut hw = SerialNetFtHardware::open(&rig.config).unwrap();
        let mut engine = Engine::holding(&rig.config).unwrap();
        let report = run(
            &mut hw,
            &mut engine,
            &mut MonotonicClock,
            &RunnerConfig {
                period_ns: 1_000_000,
                max_ticks: Some(300),
                max_overruns: 100_000,
            },
            &SafetyMonitor::new(&rig.config),
            &TimingStats::new(),
            &AtomicBool::new(false),
            (),
            (),
        );
        rig.done.store(true, Ordering::Relaxed);
        Ran {
            report,
            hw,
            commands: rig.board.join().unwrap(),
            good_records: rig.sensor.join().unwrap(),
            turned_tick: None,
        }
    };
    assert!(ran.report.fault.is_none(), "{:?}", ran.report.fault);
    motors_at_zero(&ran);
    let c = ran.hw.netft_counts();
    assert_eq!(c.malformed() + c.duplicated + c.out_of_sequence, 0, "{c:?}");
    let b = ran.hw.board_counts();
    assert_eq!((b.commands_sent, b.commands_dropped), (301, 0), "{b:?}");
}

fn rig_of(sensor: Sensor, board_stops_reading: bool) -> Rig {
    rig(sensor, board_stops_reading, STALE_S)
}
