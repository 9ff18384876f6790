//! The engine's services in iceoryx2 shared memory, under a prefix (`antenna` by default):
//!
//! | Service | Pattern | Payload |
//! |---|---|---|
//! | `PREFIX/state` | publish-subscribe, one sample per tick | [`AntennaState`] |
//! | `PREFIX/meta` | publish-subscribe, history of one | the run's [`RunMeta`] as JSON bytes |
//! | `PREFIX/command` | request-response | [`AntennaCommand`] -> [`CommandReply`] |
//!
//! The state service never blocks its one publisher: a subscriber whose buffer is full loses
//! its oldest sample (safe overflow), which the sequence numbers show. A late subscriber gets
//! the run's metadata from the meta service's history. Stale resources of a process that died
//! (SIGKILL) are removed when a node is created.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::protocol::command::{AntennaCommand, CommandReply};
use crate::protocol::meta::RunMeta;
use crate::protocol::state::AntennaState;

/// The largest subscriber buffer a subscriber may ask for (4 s at 1 kHz).
pub const MAX_SUBSCRIBER_BUFFER: usize = 4096;
/// How often (ticks) the meta publisher connects to new subscribers.
pub const META_CONNECT_TICKS: u32 = 16;
/// Subscribers one state service serves.
pub const MAX_SUBSCRIBERS: usize = 16;
/// Commands taken per tick (the rest wait): one, so that each state carries the whole
/// command it followed and a replay can apply it again.
pub const COMMANDS_PER_TICK: usize = 1;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IpcError {
    #[error("`{0}` is not a valid iceoryx2 service prefix")]
    BadPrefix(String),
    #[error("iceoryx2 node: {0}")]
    Node(String),
    #[error("service `{service}`: {detail}")]
    Service { service: String, detail: String },
    #[error("`{0}` has a publisher already: another engine runs under this prefix")]
    AlreadyPublishing(String),
    #[error("`{service}` serves {max} subscribers, all of them taken: close one to attach")]
    TooManySubscribers { service: String, max: usize },
    #[error("publishing on `{service}`: {detail}")]
    Send { service: String, detail: String },
    #[error("receiving on `{service}`: {detail}")]
    Receive { service: String, detail: String },
    #[error("the meta service's payload is not the JSON of a run: {0}")]
    BadMeta(String),
}

/// The service names under `prefix`.
pub fn service_name(prefix: &str, service: &str) -> Result<ServiceName, IpcError> {
    let name = format!("{prefix}/{service}");
    if prefix.is_empty() || prefix.contains(char::is_whitespace) {
        return Err(IpcError::BadPrefix(prefix.into()));
    }
    ServiceName::new(&name).map_err(|_| IpcError::BadPrefix(prefix.into()))
}

/// A node that leaves SIGINT/SIGTERM to the runtime, after the stale resources of dead nodes
/// are gone. Returns the node and how many dead nodes were cleaned up.
pub fn node(name: &str) -> Result<(Node<ipc::Service>, u64), IpcError> {
    // iceoryx2 warns that it runs on its default configuration, which is the intent: only
    // errors, unless IOX2_LOG_LEVEL says otherwise.
    set_log_level_from_env_or(LogLevel::Error);
    let node_name = NodeName::new(name).map_err(|e| IpcError::Node(format!("{e:?}")))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| IpcError::Node(format!("{e:?}")))?;
    // Node creation cleans up too (the default configuration); this says how many.
    let cleaned = node.try_cleanup_dead_nodes().cleanups;
    Ok((node, cleaned))
}

fn service_error(service: &str, e: impl std::fmt::Debug) -> IpcError {
    IpcError::Service {
        service: service.into(),
        detail: format!("{e:?}"),
    }
}

type StateService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, AntennaState, ()>;
type MetaService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], ()>;
type CommandService = iceoryx2::service::port_factory::request_response::PortFactory<
    ipc::Service,
    AntennaCommand,
    (),
    CommandReply,
    (),
>;

/// The engine's side: it publishes the state and the meta, and serves commands.
pub struct EngineEndpoint {
    // Field order is drop order: ports before their services, services before the node.
    state: Publisher<ipc::Service, AntennaState, ()>,
    meta: Publisher<ipc::Service, [u8], ()>,
    commands: Server<ipc::Service, AntennaCommand, (), CommandReply, ()>,
    state_name: String,
    /// Ticks since the meta publisher last looked for new subscribers.
    meta_age: std::cell::Cell<u32>,
    _services: (StateService, MetaService, CommandService),
    _node: Node<ipc::Service>,
    pub dead_nodes_cleaned: u64,
}

impl EngineEndpoint {
    pub fn create(prefix: &str, meta: &RunMeta) -> Result<Self, IpcError> {
        let (node, dead_nodes_cleaned) = node("antenna_engine")?;
        let state_name = service_name(prefix, "state")?;
        let state_service = node
            .service_builder(&state_name)
            .publish_subscribe::<AntennaState>()
            .max_publishers(1)
            .max_subscribers(MAX_SUBSCRIBERS)
            .subscriber_max_buffer_size(MAX_SUBSCRIBER_BUFFER)
            .enable_safe_overflow(true)
            .history_size(0)
            .open_or_create()
            .map_err(|e| service_error(state_name.as_str(), e))?;
        let state = state_service
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|e| match e {
                iceoryx2::port::publisher::PublisherCreateError::ExceedsMaxSupportedPublishers => {
                    IpcError::AlreadyPublishing(state_name.to_string())
                }
                e => service_error(state_name.as_str(), e),
            })?;

        let meta_name = service_name(prefix, "meta")?;
        let meta_json = serde_json::to_vec(meta).expect("RunMeta serialises");
        let meta_service = node
            .service_builder(&meta_name)
            .publish_subscribe::<[u8]>()
            .max_publishers(1)
            // Each subscriber of the state subscribes to the meta too.
            .max_subscribers(MAX_SUBSCRIBERS)
            .history_size(1)
            .subscriber_max_buffer_size(1)
            .open_or_create()
            .map_err(|e| service_error(meta_name.as_str(), e))?;
        let meta_publisher = meta_service
            .publisher_builder()
            .initial_max_slice_len(meta_json.len())
            .create()
            .map_err(|e| service_error(meta_name.as_str(), e))?;
        let sample = meta_publisher
            .loan_slice_uninit(meta_json.len())
            .map_err(|e| service_error(meta_name.as_str(), e))?;
        sample
            .write_from_slice(&meta_json)
            .send()
            .map_err(|e| service_error(meta_name.as_str(), e))?;

        let command_name = service_name(prefix, "command")?;
        let command_service = node
            .service_builder(&command_name)
            .request_response::<AntennaCommand, CommandReply>()
            .max_servers(1)
            .open_or_create()
            .map_err(|e| service_error(command_name.as_str(), e))?;
        let commands = command_service
            .server_builder()
            .create()
            .map_err(|e| service_error(command_name.as_str(), e))?;
        Ok(Self {
            state,
            meta: meta_publisher,
            commands,
            state_name: state_name.to_string(),
            meta_age: std::cell::Cell::new(0),
            _services: (state_service, meta_service, command_service),
            _node: node,
            dead_nodes_cleaned,
        })
    }

    /// Publish one state (never blocks), its `publish_time_ns` stamped at the hand-over.
    /// iceoryx2 0.10 allocates one small block per loaned sample (see the no-allocation
    /// tests); nothing else here allocates.
    pub fn publish(&self, state: &AntennaState) -> Result<(), IpcError> {
        let err = |e: &dyn std::fmt::Debug| IpcError::Send {
            service: self.state_name.clone(),
            detail: format!("{e:?}"),
        };
        let sample = self.state.loan_uninit().map_err(|e| err(&e))?;
        let mut sample = sample.write_payload(*state);
        // Stamped as it is handed over, so that subscribers measure the transport.
        sample.payload_mut().publish_time_ns = [crate::runtime::clock::monotonic_ns()];
        sample.send().map_err(|e| err(&e))?;
        // The meta is sent once; a subscriber that came later gets it from the history when
        // the publisher connects to it, which it does here (cheap when nothing changed).
        let age = self.meta_age.get() + 1;
        if age >= META_CONNECT_TICKS {
            let _ = self.meta.update_connections();
            self.meta_age.set(0);
        } else {
            self.meta_age.set(age);
        }
        Ok(())
    }

    /// Answer up to [`COMMANDS_PER_TICK`] pending commands with `handle`.
    pub fn serve_commands(
        &self,
        mut handle: impl FnMut(&AntennaCommand) -> CommandReply,
    ) -> Result<usize, IpcError> {
        let mut served = 0;
        while served < COMMANDS_PER_TICK {
            let request = self.commands.receive().map_err(|e| IpcError::Receive {
                service: "command".into(),
                detail: format!("{e:?}"),
            })?;
            let Some(request) = request else { break };
            let reply = handle(request.payload());
            // A client that went away has no one to read the answer: not the engine's problem.
            let _ = request.send_copy(reply);
            served += 1;
        }
        Ok(served)
    }
}

/// A subscriber to an engine's state (the recorder, a test).
pub struct StateSubscriber {
    subscriber: Subscriber<ipc::Service, AntennaState, ()>,
    meta: Subscriber<ipc::Service, [u8], ()>,
    _services: (StateService, MetaService),
    node: Node<ipc::Service>,
    state_name: String,
}

impl StateSubscriber {
    /// Open the engine's services (None while no engine has created them) with a buffer of
    /// `buffer` samples (at most [`MAX_SUBSCRIBER_BUFFER`]).
    pub fn open(prefix: &str, buffer: usize) -> Result<Option<Self>, IpcError> {
        let (node, _) = node("antenna_subscriber")?;
        let state_name = service_name(prefix, "state")?;
        let meta_name = service_name(prefix, "meta")?;
        use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError as E;
        let state_service = match node
            .service_builder(&state_name)
            .publish_subscribe::<AntennaState>()
            .open()
        {
            Ok(s) => s,
            Err(E::DoesNotExist) => return Ok(None),
            Err(e) => return Err(service_error(state_name.as_str(), e)),
        };
        let meta_service = match node
            .service_builder(&meta_name)
            .publish_subscribe::<[u8]>()
            .open()
        {
            Ok(s) => s,
            Err(E::DoesNotExist) => return Ok(None),
            Err(e) => return Err(service_error(meta_name.as_str(), e)),
        };
        use iceoryx2::port::subscriber::SubscriberCreateError as S;
        let subscriber_error = |service: &ServiceName, e: S| match e {
            S::ExceedsMaxSupportedSubscribers => IpcError::TooManySubscribers {
                service: service.to_string(),
                max: MAX_SUBSCRIBERS,
            },
            e => service_error(service.as_str(), e),
        };
        let subscriber = state_service
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, MAX_SUBSCRIBER_BUFFER))
            .create()
            .map_err(|e| subscriber_error(&state_name, e))?;
        let meta = meta_service
            .subscriber_builder()
            .history_request(1)
            .create()
            .map_err(|e| subscriber_error(&meta_name, e))?;
        Ok(Some(Self {
            subscriber,
            meta,
            _services: (state_service, meta_service),
            node,
            state_name: state_name.to_string(),
        }))
    }

    /// The next state, if one is waiting.
    pub fn receive(&self) -> Result<Option<AntennaState>, IpcError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(IpcError::Receive {
                service: self.state_name.clone(),
                detail: format!("{e:?}"),
            }),
        }
    }

    /// The run's metadata, once it has arrived.
    pub fn meta(&self) -> Result<Option<RunMeta>, IpcError> {
        match self.meta.receive() {
            Ok(Some(sample)) => serde_json::from_slice(sample.payload())
                .map(Some)
                .map_err(|e| IpcError::BadMeta(e.to_string())),
            Ok(None) => Ok(None),
            Err(e) => Err(IpcError::Receive {
                service: "meta".into(),
                detail: format!("{e:?}"),
            }),
        }
    }

    /// The engine's publisher is connected.
    pub fn has_publisher(&self) -> bool {
        self._services.0.dynamic_config().number_of_publishers() > 0
    }

    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }
}
