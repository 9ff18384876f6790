//! Drivers for the robot's real devices.
//!
//! - [`framing`]: COBS frames with a CRC-16, the serial board's wire format.
//! - [`serial_board`]: the motor and encoder board on a serial line.
//! - [`netft`]: the ATI Net F/T force/torque sensor over UDP (RDT).
//! - `comedi` (the `comedi` feature): the paper's NI PCI-6229 and PCI-6220 through comedi.

#[cfg(feature = "comedi")]
pub mod comedi;
pub mod framing;
pub mod netft;
pub mod serial_board;
