//! The paper's DAQ cards on Linux through comedi (Debian's `libcomedi-dev`), behind the
//! `comedi` cargo feature: the NI PCI-6229 (ni_pcimio) reads the two encoders on its counters
//! and the limit switches on its digital lines and drives the motor amplifiers from its analog
//! outputs; the NI PCI-6220 reads the F/T transducer's six gauge voltages, which the
//! transducer's calibration matrix turns into a wrench.
//!
//! Subdevices are ni_pcimio's layout: 0 analog in, 1 analog out, 2 digital I/O, 11 and 12 the
//! general-purpose counters (set up as quadrature decoders by the card's comedi configuration).
//! Without a card the library's calls fail, and the driver says which and why.

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};

use antenna_core::config::Config;

use antenna_core::hardware::{
    Device, Hardware, HardwareError, LimitSwitches, MotorCommand, SensorFrame, Wrench,
};

type Lsampl = c_uint;

#[repr(C)]
struct ComediRange {
    min: f64,
    max: f64,
    unit: c_uint,
}

#[link(name = "comedi")]
unsafe extern "C" {
    fn comedi_open(path: *const c_char) -> *mut c_void;
    fn comedi_close(dev: *mut c_void) -> c_int;
    fn comedi_data_read(
        dev: *mut c_void,
        subdev: c_uint,
        chan: c_uint,
        range: c_uint,
        aref: c_uint,
        data: *mut Lsampl,
    ) -> c_int;
    fn comedi_data_write(
        dev: *mut c_void,
        subdev: c_uint,
        chan: c_uint,
        range: c_uint,
        aref: c_uint,
        data: Lsampl,
    ) -> c_int;
    fn comedi_dio_read(dev: *mut c_void, subdev: c_uint, chan: c_uint, bit: *mut c_uint) -> c_int;
    fn comedi_get_maxdata(dev: *mut c_void, subdev: c_uint, chan: c_uint) -> Lsampl;
    fn comedi_get_range(
        dev: *mut c_void,
        subdev: c_uint,
        chan: c_uint,
        range: c_uint,
    ) -> *mut ComediRange;
    fn comedi_to_phys(data: Lsampl, range: *const ComediRange, maxdata: Lsampl) -> f64;
    fn comedi_from_phys(data: f64, range: *const ComediRange, maxdata: Lsampl) -> Lsampl;
    fn comedi_errno() -> c_int;
    fn comedi_strerror(errnum: c_int) -> *const c_char;
}

pub const AI: c_uint = 0;
pub const AO: c_uint = 1;
pub const DIO: c_uint = 2;
pub const COUNTERS: [c_uint; 2] = [11, 12];
const AREF_GROUND: c_uint = 0;

/// A card that could not be opened.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ComediError {
    #[error("comedi: the device path {0:?} holds a NUL byte")]
    NulInPath(String),
    #[error("comedi: cannot open {path}: {reason} (error {code})")]
    Open {
        path: String,
        reason: String,
        code: i32,
    },
}

/// The last comedi call's failure, on the tick path: its code, nothing allocated.
fn last_error(operation: &'static str) -> HardwareError {
    // SAFETY: comedi_errno reads the library's thread-local error number.
    let code = unsafe { comedi_errno() };
    HardwareError::Driver {
        device: Device::Daq,
        operation,
        code,
    }
}

/// The words for a comedi error code.
fn describe(code: c_int) -> String {
    // SAFETY: comedi_strerror returns a static string for any code.
    let msg = unsafe { CStr::from_ptr(comedi_strerror(code)) };
    msg.to_string_lossy().into_owned()
}

/// The F/T transducer's wrench from its six gauge voltages.
pub fn apply_calibration(matrix: &[[f64; 6]; 6], volts: &[f64; 6]) -> Wrench {
    let mut out = [0.0; 6];
    for (o, row) in out.iter_mut().zip(matrix) {
        *o = row.iter().zip(volts).map(|(a, v)| a * v).sum();
    }
    Wrench {
        force_n: [out[0], out[1], out[2]],
        torque_nm: [out[3], out[4], out[5]],
    }
}

/// One opened comedi card.
#[derive(Debug)]
struct Card {
    handle: *mut c_void,
    path: String,
}

impl Card {
    fn open(path: &str) -> Result<Self, ComediError> {
        let c = CString::new(path).map_err(|_| ComediError::NulInPath(path.into()))?;
        // SAFETY: c is a valid NUL-terminated path.
        let handle = unsafe { comedi_open(c.as_ptr()) };
        if handle.is_null() {
            // SAFETY: comedi_errno reads the library's thread-local error number.
            let code = unsafe { comedi_errno() };
            return Err(ComediError::Open {
                path: path.into(),
                reason: describe(code),
                code,
            });
        }
        Ok(Self {
            handle,
            path: path.into(),
        })
    }
    fn read(&self, subdev: c_uint, chan: c_uint) -> Result<Lsampl, HardwareError> {
        let mut v: Lsampl = 0;
        // SAFETY: the handle is open; v is a valid out-pointer.
        if unsafe { comedi_data_read(self.handle, subdev, chan, 0, AREF_GROUND, &mut v) } < 0 {
            return Err(last_error("data_read"));
        }
        Ok(v)
    }
    fn read_volts(&self, subdev: c_uint, chan: c_uint) -> Result<f64, HardwareError> {
        let raw = self.read(subdev, chan)?;
        // SAFETY: the handle is open; the range pointer is owned by the library.
        unsafe {
            let range = comedi_get_range(self.handle, subdev, chan, 0);
            if range.is_null() {
                return Err(last_error("get_range"));
            }
            Ok(comedi_to_phys(
                raw,
                range,
                comedi_get_maxdata(self.handle, subdev, chan),
            ))
        }
    }
    fn write_volts(&self, subdev: c_uint, chan: c_uint, volts: f64) -> Result<(), HardwareError> {
        // SAFETY: as above.
        unsafe {
            let range = comedi_get_range(self.handle, subdev, chan, 0);
            if range.is_null() {
                return Err(last_error("get_range"));
            }
            let raw = comedi_from_phys(volts, range, comedi_get_maxdata(self.handle, subdev, chan));
            if comedi_data_write(self.handle, subdev, chan, 0, AREF_GROUND, raw) < 0 {
                return Err(last_error("data_write"));
            }
        }
        Ok(())
    }
    fn bit(&self, chan: c_uint) -> Result<bool, HardwareError> {
        let mut b: c_uint = 0;
        // SAFETY: the handle is open; b is a valid out-pointer.
        if unsafe { comedi_dio_read(self.handle, DIO, chan, &mut b) } < 0 {
            return Err(last_error("dio_read"));
        }
        Ok(b != 0)
    }
}

impl Drop for Card {
    fn drop(&mut self) {
        // SAFETY: the handle is open and closed once.
        unsafe { comedi_close(self.handle) };
    }
}

// SAFETY: a comedi handle is used from one thread at a time (the runner's).
unsafe impl Send for Card {}

/// The two cards as a `Hardware` backend.
#[derive(Debug)]
pub struct ComediHardware {
    motion: Card,
    ft: Card,
    calibration: [[f64; 6]; 6],
    counts_per_rad: [f64; 2],
    output_scale: [f64; 2],
    tick_s: f64,
    tick: u64,
}

impl ComediHardware {
    pub fn open(config: &Config) -> Result<Self, ComediError> {
        let h = &config.hardware;
        Ok(Self {
            motion: Card::open(&h.comedi_motion_device)?,
            ft: Card::open(&h.comedi_ft_device)?,
            calibration: h.ft_calibration,
            counts_per_rad: h.encoder_counts_per_rad,
            output_scale: h.motor_output_scale,
            tick_s: config.simulation.tick_s,
            tick: 0,
        })
    }
    pub fn devices(&self) -> (&str, &str) {
        (&self.motion.path, &self.ft.path)
    }
}

impl Hardware for ComediHardware {
    fn read_sensors(&mut self) -> Result<SensorFrame, HardwareError> {
        let mut encoder = [0.0; 2];
        for i in 0..2 {
            encoder[i] = self.motion.read(COUNTERS[i], 0)? as i32 as f64 / self.counts_per_rad[i];
        }
        let mut volts = [0.0; 6];
        for (c, v) in volts.iter_mut().enumerate() {
            *v = self.ft.read_volts(AI, c as c_uint)?;
        }
        let limit_switches = LimitSwitches {
            azimuth_min: self.motion.bit(0)?,
            azimuth_max: self.motion.bit(1)?,
            attitude_min: self.motion.bit(2)?,
            attitude_max: self.motion.bit(3)?,
        };
        self.tick += 1;
        Ok(SensorFrame {
            tick: self.tick,
            time_s: self.tick as f64 * self.tick_s,
            encoder_rad: encoder,
            wrench: apply_calibration(&self.calibration, &volts),
            limit_switches,
            // The gauges' amplifiers saturate near +-10 V.
            wrench_saturated: volts.iter().any(|v| v.abs() >= 9.99),
        })
    }
    fn write_command(&mut self, command: &MotorCommand) -> Result<(), HardwareError> {
        for (i, &v) in command.voltage_v.iter().enumerate() {
            if !v.is_finite() {
                return Err(HardwareError::NonFiniteCommand { index: i, value: v });
            }
            self.motion
                .write_volts(AO, i as c_uint, v * self.output_scale[i])?;
        }
        Ok(())
    }
    fn stop_motors(&mut self) -> Result<(), HardwareError> {
        let a = self.motion.write_volts(AO, 0, 0.0);
        let b = self.motion.write_volts(AO, 1, 0.0);
        a.and(b)
    }
    fn tick_s(&self) -> f64 {
        self.tick_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_calibration_matrix_maps_gauges_to_the_wrench() {
        let mut m = [[0.0; 6]; 6];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = (i + 1) as f64;
        }
        m[0][5] = 0.5;
        let w = apply_calibration(&m, &[1.0, 1.0, 1.0, 1.0, 1.0, 2.0]);
        assert_eq!(w.force_n, [2.0, 2.0, 3.0]);
        assert_eq!(w.torque_nm, [4.0, 5.0, 12.0]);
    }

    #[test]
    fn without_a_card_the_library_call_fails_clearly() {
        let mut c = Config::default();
        c.hardware.comedi_motion_device = "/dev/comedi-not-here".into();
        let e = ComediHardware::open(&c).unwrap_err().to_string();
        assert!(e.contains("/dev/comedi-not-here"), "{e}");
    }
}
