//! The robot as a `Hardware` backend: the serial motor and encoder board and the ATI Net F/T.
//!
//! Each read polls both devices without blocking, each a bounded amount
//! (`hardware.netft_max_datagrams_per_tick`). No new board state for `hardware.stale_after_s`,
//! a board whose watchdog tripped, or a Net F/T fault (status word, no new valid record, a
//! flood that keeps its queue full) make the read fail, which the runner's safety treats as a
//! cut. A write fails when the board's line dropped more commands than
//! `hardware.serial_max_dropped_commands` of the last 64; stopping the motors fails when the
//! last command (0 V, disabled) has not left within `hardware.serial_stop_timeout_s`, so a run
//! never reports motors stopped that were not told. Encoder angles are counts over
//! `encoder_counts_per_rad`, relative to the counts of the first state (the motors start at
//! their zero, as the paper's experiments did).

use std::net::SocketAddr;
use std::time::Instant;

use antenna_core::config::Config;

use antenna_core::hardware::{Device, Hardware, HardwareError, MotorCommand, SensorFrame, Wrench};

use crate::drivers::netft::{NetFt, NetFtConfig, NetFtCounts, NetFtError, NetFtFault};
use crate::drivers::serial_board::{SerialBoard, SerialCounts, SerialError};

/// The robot could not be opened or probed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    #[error(transparent)]
    Serial(#[from] SerialError),
    #[error(transparent)]
    NetFt(#[from] NetFtError),
    #[error("the Net F/T address {0:?} is not an IP address with a port")]
    BadAddress(String),
    #[error(
        "no data within {timeout_s} s: the board {}, the Net F/T {}",
        if *.board_answered { "answered" } else { "was silent" },
        if *.netft_answered { "answered" } else { "was silent" }
    )]
    Silent {
        timeout_s: f64,
        board_answered: bool,
        netft_answered: bool,
    },
}

/// The board's error on the tick path: its OS error, nothing allocated.
fn board_error(e: SerialError) -> HardwareError {
    match e {
        SerialError::NonFiniteCommand { index, value } => {
            HardwareError::NonFiniteCommand { index, value }
        }
        SerialError::Io {
            operation,
            kind,
            errno,
        } => HardwareError::Io {
            device: Device::MotorBoard,
            operation,
            kind,
            errno,
        },
        SerialError::CommandsDropped {
            dropped,
            window,
            allowed,
        } => HardwareError::CommandsDropped {
            device: Device::MotorBoard,
            dropped,
            window,
            allowed,
        },
        SerialError::StopUnconfirmed { waited_s, unsent } => HardwareError::StopUnconfirmed {
            device: Device::MotorBoard,
            waited_s,
            unsent,
        },
        // Only `open` fails so.
        SerialError::Open { .. } => unreachable!("an open board does not fail to open"),
    }
}

/// What the robot's devices did: every kind of datagram, frame and command counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct DeviceCounts {
    pub board: SerialCounts,
    pub netft: NetFtCounts,
}

/// The serial board and the Net F/T.
#[derive(Debug)]
pub struct SerialNetFtHardware {
    board: SerialBoard,
    ft: NetFt,
    counts_per_rad: [f64; 2],
    zero_counts: Option<[i32; 2]>,
    stale_after_s: f64,
    stop_timeout_s: f64,
    tick_s: f64,
    start: Instant,
    last_state_s: f64,
    tick: u64,
    wrench: Wrench,
}

impl SerialNetFtHardware {
    /// Open both devices (the configuration was validated).
    pub fn open(config: &Config) -> Result<Self, RobotError> {
        let h = &config.hardware;
        let mut board = SerialBoard::open(&h.serial_port, h.serial_baud)?;
        board.set_allowed_drops(h.serial_max_dropped_commands);
        let address: SocketAddr = h
            .netft_address
            .parse()
            .map_err(|_| RobotError::BadAddress(h.netft_address.clone()))?;
        let mut ft_config = NetFtConfig::new(address);
        ft_config.counts_per_force = h.netft_counts_per_force;
        ft_config.counts_per_torque = h.netft_counts_per_torque;
        ft_config.stale_after_s = h.stale_after_s;
        ft_config.max_datagrams_per_poll = h.netft_max_datagrams_per_tick as usize;
        let ft = NetFt::connect(ft_config, 0.0)?;
        Ok(Self {
            board,
            ft,
            counts_per_rad: h.encoder_counts_per_rad,
            zero_counts: None,
            stale_after_s: h.stale_after_s,
            stop_timeout_s: h.serial_stop_timeout_s,
            tick_s: config.simulation.tick_s,
            start: Instant::now(),
            last_state_s: 0.0,
            tick: 0,
            wrench: Wrench::default(),
        })
    }

    /// Both devices' counters, as a run reports them.
    pub fn device_counts(&self) -> DeviceCounts {
        DeviceCounts {
            board: self.board.counts(),
            netft: self.ft.counts(),
        }
    }
    pub fn board_counts(&self) -> SerialCounts {
        self.board.counts()
    }
    pub fn netft_counts(&self) -> NetFtCounts {
        self.ft.counts()
    }

    /// Wait up to `timeout_s` for data from both devices, moving nothing (for `antenna check`).
    pub fn probe(&mut self, timeout_s: f64) -> Result<String, RobotError> {
        let start = Instant::now();
        let mut wrench = None;
        while start.elapsed().as_secs_f64() < timeout_s {
            self.board.poll()?;
            if let Ok(Some(w)) = self.ft.poll(start.elapsed().as_secs_f64()) {
                wrench = Some(w);
            }
            if let (Some(s), Some(w)) = (self.board.latest(), wrench) {
                return Ok(format!(
                    "board: encoder counts {:?}, limits {:?}, watchdog tripped {}; Net F/T: force {:?} N, torque {:?} N m",
                    s.encoder_counts,
                    s.limits.as_array(),
                    s.watchdog_tripped,
                    w.force_n,
                    w.torque_nm
                ));
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        Err(RobotError::Silent {
            timeout_s,
            board_answered: self.board.latest().is_some(),
            netft_answered: wrench.is_some(),
        })
    }
}

impl Hardware for SerialNetFtHardware {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        let now = self.start.elapsed().as_secs_f64();
        let fresh = self.board.poll().map_err(board_error)?;
        if fresh > 0 {
            self.last_state_s = now;
        }
        let age_s = now - self.last_state_s;
        let state = self
            .board
            .latest()
            .filter(|_| age_s <= self.stale_after_s)
            .ok_or(HardwareError::Stale {
                device: Device::MotorBoard,
                age_s,
                limit_s: self.stale_after_s,
            })?;
        if state.watchdog_tripped {
            return Err(HardwareError::WatchdogTripped);
        }
        match self.ft.poll(now) {
            Ok(Some(w)) => self.wrench = w,
            Ok(None) => {}
            Err(NetFtFault::Status(status)) => return Err(HardwareError::SensorStatus { status }),
            Err(NetFtFault::Stale(age_s)) => {
                return Err(HardwareError::Stale {
                    device: Device::ForceTorque,
                    age_s,
                    limit_s: self.stale_after_s,
                });
            }
            Err(NetFtFault::Flooded(age_s)) => {
                return Err(HardwareError::Flooded {
                    device: Device::ForceTorque,
                    per_tick: self.ft.config().max_datagrams_per_poll as u32,
                    age_s,
                    limit_s: self.stale_after_s,
                });
            }
        }
        let zero = *self.zero_counts.get_or_insert(state.encoder_counts);
        self.tick += 1;
        Ok(SensorFrame {
            tick: self.tick,
            time_s: now,
            encoder_rad: [0, 1].map(|i| {
                (state.encoder_counts[i].wrapping_sub(zero[i])) as f64 / self.counts_per_rad[i]
            }),
            wrench: self.wrench,
            limit_switches: state.limits,
            wrench_saturated: false,
        })
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        self.board
            .send(command.voltage_v, true)
            .map(|_| ())
            .map_err(board_error)
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        let board = self.board.stop(self.stop_timeout_s);
        let _ = self.ft.stop();
        board.map_err(board_error)
    }
    fn tick_s(&self) -> f64 {
        self.tick_s
    }
}
