//! What crosses the engine's process boundary, as plain data: the state of each tick
//! ([`state::AntennaState`], published and logged byte for byte), operator commands and their
//! replies ([`command`]), and the run's metadata ([`meta::RunMeta`]). The runner builds the
//! states; telemetry publishes them, logs record them, replay reads them back.

pub mod command;
pub mod meta;
pub mod state;
