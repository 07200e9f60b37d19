//! A ROS 2 node on rmw_zenoh without ROS: the pure-Rust `zenoh` crate with rmw_zenoh's
//! conventions ([`names`], [`attachment`]), so that `ros2 node list`, `ros2 topic list/echo/hz`
//! with `RMW_IMPLEMENTATION=rmw_zenoh_cpp` see the node and its topics.
//!
//! * [`Connection`]: how to reach the Zenoh network (default: client of a router at
//!   `tcp/127.0.0.1:7447`, multicast scouting off, listening nowhere).
//! * `RosNode` (feature `session`, like everything that opens a Zenoh session): one Zenoh
//!   session with a node liveliness token (`NN`); publishers (`MP`) and subscriptions (`MS`)
//!   with their own tokens. Transient-local publishers are zenoh-ext
//!   advanced publishers with a cache of `depth` samples, publisher detection and sporadic
//!   heartbeat miss detection, as rmw_zenoh declares them, so late-joining ROS subscribers
//!   get the latest sample.
//! * Every sample carries the 33-byte rmw attachment (sequence number, source timestamp,
//!   publisher GID).
#![warn(missing_docs)]

pub mod attachment;
pub mod names;

#[cfg(feature = "session")]
use attachment::Attachment;
#[cfg(feature = "session")]
use names::{Durability, Entity, EntityKind, Qos};
#[cfg(feature = "session")]
use ros2_msgs::{typedesc, Message};
#[cfg(feature = "session")]
use std::marker::PhantomData;
use std::path::PathBuf;
#[cfg(feature = "session")]
use std::sync::atomic::{AtomicI64, AtomicU32, Ordering};
#[cfg(feature = "session")]
use std::sync::Arc;
#[cfg(feature = "session")]
use zenoh::Wait;

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A Zenoh operation failed.
    #[error("zenoh: {what}: {source}")]
    Zenoh {
        /// What was attempted.
        what: String,
        /// Zenoh's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A Zenoh configuration file that could not be read.
    #[error("{}: zenoh configuration: {source}", path.display())]
    Config {
        /// The file.
        path: PathBuf,
        /// Zenoh's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An invalid ROS name.
    #[error("`{name}` is not a valid ROS topic name")]
    TopicName {
        /// The name.
        name: String,
    },
    /// A malformed liveliness token.
    #[error("liveliness token `{key}`: bad {what}")]
    Liveliness {
        /// The key expression.
        key: String,
        /// The part that is wrong.
        what: &'static str,
    },
    /// An attachment of the wrong length or layout.
    #[error("rmw attachment of {len} bytes (expected 33)")]
    Attachment {
        /// Its length.
        len: usize,
    },
    /// A message type without a definition.
    #[error(transparent)]
    Msg(#[from] ros2_msgs::Error),
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(feature = "session")]
fn zerr(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> Error {
    let what = what.into();
    move |source| Error::Zenoh { what, source }
}

/// Session role.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Connects to a router (or peer) and routes through it.
    Client,
    /// Talks to other peers directly.
    Peer,
    /// A router (tests, or a robot without `rmw_zenohd`).
    Router,
}

/// How to reach the Zenoh network.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connection {
    /// A json5 Zenoh configuration file (then `mode`/`connect`/`listen` apply on top).
    pub config_file: Option<PathBuf>,
    /// Session mode.
    pub mode: Mode,
    /// Endpoints to connect to (default `tcp/127.0.0.1:7447`, the rmw_zenoh router).
    pub connect: Vec<String>,
    /// Endpoints to listen on (default none).
    pub listen: Vec<String>,
}

impl Default for Connection {
    fn default() -> Self {
        Self {
            config_file: None,
            mode: Mode::Client,
            connect: vec!["tcp/127.0.0.1:7447".into()],
            listen: Vec::new(),
        }
    }
}

#[cfg(feature = "session")]
impl Connection {
    /// The Zenoh configuration: multicast scouting off; listen only where asked.
    pub fn zenoh_config(&self) -> Result<zenoh::Config> {
        let mut c = match &self.config_file {
            Some(p) => zenoh::Config::from_file(p).map_err(|source| Error::Config {
                path: p.clone(),
                source,
            })?,
            None => zenoh::Config::default(),
        };
        let mode = match self.mode {
            Mode::Client => "client",
            Mode::Peer => "peer",
            Mode::Router => "router",
        };
        let json = |v: &[String]| {
            let items: Vec<String> = v.iter().map(|e| format!("{e:?}")).collect();
            format!("[{}]", items.join(","))
        };
        let mut set = |k: &str, v: String| {
            c.insert_json5(k, &v)
                .map_err(zerr(format!("configuration {k} = {v}")))
        };
        set("mode", format!("{mode:?}"))?;
        if self.config_file.is_none() {
            set("scouting/multicast/enabled", "false".into())?;
            set("listen/endpoints", json(&self.listen))?;
            set("connect/endpoints", json(&self.connect))?;
        } else {
            if !self.listen.is_empty() {
                set("listen/endpoints", json(&self.listen))?;
            }
            if !self.connect.is_empty() {
                set("connect/endpoints", json(&self.connect))?;
            }
        }
        Ok(c)
    }
}

#[cfg(feature = "session")]
/// Open a bare Zenoh session (no ROS entity): a router or peer for tests and for the
/// simulator, or a client for tools.
pub fn open_session(conn: &Connection) -> Result<zenoh::Session> {
    zenoh::open(conn.zenoh_config()?)
        .wait()
        .map_err(zerr("opening the session"))
}

/// The identity of a node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeName {
    /// ROS domain id (`ROS_DOMAIN_ID`).
    pub domain_id: u32,
    /// Namespace (`/` for none).
    pub namespace: String,
    /// Node name.
    pub name: String,
}

#[cfg(feature = "session")]
/// A received sample, checked against the expected type.
#[derive(Debug, Clone)]
pub struct RawSample {
    /// The topic (fully qualified).
    pub topic: String,
    /// The DDS type name in the key expression.
    pub dds_type: String,
    /// The type hash in the key expression.
    pub type_hash: String,
    /// The CDR bytes.
    pub payload: Vec<u8>,
    /// The rmw attachment, if there was a valid one.
    pub attachment: Option<Attachment>,
}

#[cfg(feature = "session")]
impl RawSample {
    /// Whether the key expression names type `T` with its hash.
    pub fn is<T: Message>(&self) -> bool {
        typedesc::dds_type_name(T::TYPE).is_ok_and(|t| t == self.dds_type)
            && typedesc::rihs01(T::TYPE).is_ok_and(|h| h == self.type_hash)
    }
}

#[cfg(feature = "session")]
/// One ROS 2 node on one Zenoh session.
pub struct RosNode {
    session: zenoh::Session,
    name: NodeName,
    zid: String,
    next_id: AtomicU32,
    _token: zenoh::liveliness::LivelinessToken,
}

#[cfg(feature = "session")]
impl std::fmt::Debug for RosNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosNode")
            .field("name", &self.name)
            .field("zid", &self.zid)
            .finish_non_exhaustive()
    }
}

#[cfg(feature = "session")]
enum Inner {
    Plain(zenoh::pubsub::Publisher<'static>),
    Advanced(zenoh_ext::AdvancedPublisher<'static>),
}

#[cfg(feature = "session")]
/// A typed publisher.
pub struct Publisher<M> {
    inner: Inner,
    gid: [u8; 16],
    seq: AtomicI64,
    topic: String,
    _token: zenoh::liveliness::LivelinessToken,
    _m: PhantomData<fn(&M)>,
}

#[cfg(feature = "session")]
impl<M> std::fmt::Debug for Publisher<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Publisher")
            .field("topic", &self.topic)
            .finish_non_exhaustive()
    }
}

// Held only: dropping the subscriber undeclares it.
#[cfg(feature = "session")]
#[allow(dead_code)]
enum SubInner {
    Plain(zenoh::pubsub::Subscriber<()>),
    Advanced(zenoh_ext::AdvancedSubscriber<()>),
}

#[cfg(feature = "session")]
/// A subscription; dropping it undeclares it.
pub struct Subscription {
    _sub: SubInner,
    _token: zenoh::liveliness::LivelinessToken,
}

#[cfg(feature = "session")]
impl std::fmt::Debug for Subscription {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Subscription").finish_non_exhaustive()
    }
}

#[cfg(feature = "session")]
fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0)
}

#[cfg(feature = "session")]
impl RosNode {
    /// Open the session and declare the node.
    pub fn open(conn: &Connection, name: NodeName) -> Result<Self> {
        let session = open_session(conn)?;
        let zid = session.zid().to_string();
        let node = Entity {
            domain_id: name.domain_id,
            zid: zid.clone(),
            nid: "0".into(),
            id: "0".into(),
            kind: EntityKind::Node,
            enclave: "/".into(),
            namespace: name.namespace.clone(),
            node: name.name.clone(),
            topic: None,
        };
        let token = session
            .liveliness()
            .declare_token(node.keyexpr())
            .wait()
            .map_err(zerr("declaring the node token"))?;
        Ok(Self {
            session,
            name,
            zid,
            next_id: AtomicU32::new(1),
            _token: token,
        })
    }

    /// The Zenoh session id (lowercase hex).
    pub fn zid(&self) -> &str {
        &self.zid
    }

    /// The node's name.
    pub fn name(&self) -> &NodeName {
        &self.name
    }

    fn entity(&self, kind: EntityKind, topic: &str, ty: &str, qos: Qos) -> Result<Entity> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        Ok(Entity {
            domain_id: self.name.domain_id,
            zid: self.zid.clone(),
            nid: "0".into(),
            id: id.to_string(),
            kind,
            enclave: "/".into(),
            namespace: self.name.namespace.clone(),
            node: self.name.name.clone(),
            topic: Some((
                names::qualify(topic, &self.name.namespace)?,
                typedesc::dds_type_name(ty)?,
                typedesc::rihs01(ty)?,
                qos,
            )),
        })
    }

    /// Declare a publisher of `M` on `topic`.
    pub fn publisher<M: Message>(&self, topic: &str, qos: Qos) -> Result<Publisher<M>> {
        let e = self.entity(EntityKind::Publisher, topic, M::TYPE, qos)?;
        let (full, dds, hash, _) = e.topic.clone().expect("set by entity()");
        let key = names::topic_keyexpr(self.name.domain_id, &full, &dds, &hash);
        let reliability = if qos.reliable {
            zenoh::qos::Reliability::Reliable
        } else {
            zenoh::qos::Reliability::BestEffort
        };
        let builder = self
            .session
            .declare_publisher(key.clone())
            .congestion_control(zenoh::qos::CongestionControl::Drop)
            .reliability(reliability);
        let inner = match qos.durability {
            Durability::Volatile => Inner::Plain(
                builder
                    .wait()
                    .map_err(zerr(format!("declaring publisher {key}")))?,
            ),
            Durability::TransientLocal => {
                use zenoh_ext::{AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};
                let mut b = builder
                    .cache(CacheConfig::default().max_samples(qos.depth.max(1)))
                    .publisher_detection();
                if qos.reliable {
                    b = b.sample_miss_detection(
                        MissDetectionConfig::default()
                            .sporadic_heartbeat(std::time::Duration::from_millis(500)),
                    );
                }
                Inner::Advanced(
                    b.wait()
                        .map_err(zerr(format!("declaring publisher {key}")))?,
                )
            }
        };
        let token = self
            .session
            .liveliness()
            .declare_token(e.keyexpr())
            .wait()
            .map_err(zerr("declaring a publisher token"))?;
        Ok(Publisher {
            inner,
            gid: e.gid(),
            seq: AtomicI64::new(1),
            topic: full,
            _token: token,
            _m: PhantomData,
        })
    }

    /// Subscribe to `topic`, expecting type `type_name`. The callback gets every sample on the
    /// topic whatever its type (so a publisher of the wrong type can be reported); check with
    /// [`RawSample::is`].
    pub fn subscribe(
        &self,
        topic: &str,
        type_name: &str,
        qos: Qos,
        callback: impl Fn(RawSample) + Send + Sync + 'static,
    ) -> Result<Subscription> {
        let e = self.entity(EntityKind::Subscription, topic, type_name, qos)?;
        let (full, _, _, _) = e.topic.clone().expect("set by entity()");
        let key = format!("{}/{}/*/*", self.name.domain_id, full.trim_matches('/'));
        let topic_c = full.clone();
        let cb = move |s: zenoh::sample::Sample| {
            let k = s.key_expr().as_str();
            let mut it = k.rsplitn(3, '/');
            let (hash, dds) = (it.next().unwrap_or(""), it.next().unwrap_or(""));
            callback(RawSample {
                topic: topic_c.clone(),
                dds_type: dds.to_string(),
                type_hash: hash.to_string(),
                payload: s.payload().to_bytes().into_owned(),
                attachment: s
                    .attachment()
                    .and_then(|a| Attachment::decode(&a.to_bytes()).ok()),
            })
        };
        let builder = self.session.declare_subscriber(key.clone());
        let what = || format!("declaring subscriber {key}");
        let sub = match qos.durability {
            Durability::Volatile => {
                SubInner::Plain(builder.callback(cb).wait().map_err(zerr(what()))?)
            }
            Durability::TransientLocal => {
                // As rmw_zenoh: query the advanced publishers' caches, late joiners included.
                use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig};
                SubInner::Advanced(
                    builder
                        .history(HistoryConfig::default().detect_late_publishers())
                        .callback(cb)
                        .wait()
                        .map_err(zerr(what()))?,
                )
            }
        };
        let token = self
            .session
            .liveliness()
            .declare_token(e.keyexpr())
            .wait()
            .map_err(zerr("declaring a subscription token"))?;
        Ok(Subscription {
            _sub: sub,
            _token: token,
        })
    }

    /// The session, for what this crate does not wrap.
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }
}

#[cfg(feature = "session")]
impl<M: Message> Publisher<M> {
    /// Publish a message.
    pub fn publish(&self, msg: &M) -> Result<()> {
        self.publish_cdr(msg.encode())
    }

    /// Publish CDR bytes of `M` (for messages encoded once and sent to several sinks).
    pub fn publish_cdr(&self, cdr: Vec<u8>) -> Result<()> {
        let att = Attachment {
            sequence_number: self.seq.fetch_add(1, Ordering::Relaxed),
            source_timestamp_ns: now_ns(),
            source_gid: self.gid,
        }
        .encode()
        .to_vec();
        let what = || format!("publishing on {}", self.topic);
        match &self.inner {
            Inner::Plain(p) => p.put(cdr).attachment(att).wait().map_err(zerr(what())),
            Inner::Advanced(p) => p.put(cdr).attachment(att).wait().map_err(zerr(what())),
        }
    }

    /// The fully qualified topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

#[cfg(feature = "session")]
/// Shared handle type for publishers used from several threads.
pub type SharedPublisher<M> = Arc<Publisher<M>>;
