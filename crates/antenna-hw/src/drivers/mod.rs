//! Drivers for the robot's real devices.
//!
//! - [`framing`]: COBS frames with a CRC-16, the serial board's wire format.
//! - [`serial_board`]: the motor and encoder board on a serial line.
//! - [`netft`]: the ATI Net F/T force/torque sensor over UDP (RDT).

pub mod framing;
pub mod netft;
pub mod serial_board;
