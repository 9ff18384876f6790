//! [`RunMeta`]: what a late subscriber or a log's reader needs to know about a run.

/// What a late subscriber (the recorder, say) needs to know about the run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunMeta {
    /// The antenna software's version.
    pub software_version: String,
    /// The run's configuration, as TOML.
    pub config_toml: String,
    pub state_type_name: String,
    pub state_version: u32,
    pub state_size: usize,
    /// What runs: "twin", "serial_netft", "comedi".
    pub backend: String,
    /// Wall-clock start (ns since the Unix epoch).
    pub started_unix_ns: u64,
}

impl RunMeta {
    pub fn new(config: &antenna_core::config::Config, backend: &str) -> Self {
        Self {
            software_version: env!("CARGO_PKG_VERSION").into(),
            config_toml: config.to_toml_string(),
            state_type_name: crate::protocol::state::STATE_TYPE_NAME.into(),
            state_version: crate::protocol::state::STATE_VERSION,
            state_size: crate::protocol::state::AntennaState::SIZE,
            backend: backend.into(),
            started_unix_ns: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64),
        }
    }
}
