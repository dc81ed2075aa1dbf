//! Live view: a Foxglove WebSocket server (the Foxglove SDK) streaming the boat while a run
//! goes: every bus topic of interest as JSON on its own channel, the boat's pose as a frame
//! transform, its trajectory, and the pool with the course's bars as a scene.
//!
//! Clients may speak the protocol under either of its names, `foxglove.sdk.v1` (the Foxglove
//! app, the SDK) or `foxglove.websocket.v1` (`@foxglove/ws-protocol`, Lichtblick): see
//! `front.rs`. The server announces the `time` capability and sends the run's sim time after
//! every step, the time source of every message's log time, so the app's clock and plots
//! follow the run at whatever pace it goes.
//!
//! The service only forwards; pacing a lockstep run to real time is the runner's job (the
//! service never reads a clock).

use std::sync::{Arc, Mutex};

use foxglove::messages::{
    line_primitive, Color, CubePrimitive, FrameTransform, LinePrimitive, Point3, Pose,
    PosesInFrame, Quaternion, SceneEntity, SceneUpdate, Timestamp, Vector3,
};
use foxglove::websocket::Capability;
use foxglove::{Channel, ChannelBuilder, Context, PartialMetadata, RawChannel, Schema};
use foxglove::{WebSocketServer, WebSocketServerHandle};
use sailbench_bus::{BusError, Node, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::{
    dispatch_topic, Message, TruePose, COMPASS, ENERGY, MOTOR_CMD, NAV, POSE, POWER, RUDDER_CMD,
    RUDDER_STATE, SAIL_CMD, SAIL_STATE, TOPICS,
};

use crate::cdr::JSON_MESSAGE_ENCODING;
use crate::schema::{json_schema, JSON_SCHEMA_ENCODING};

mod front;

pub use front::{
    HANDSHAKE_TIMEOUT, MAX_BAD_MESSAGES, MAX_CLIENTS, MAX_CLIENT_MESSAGE, MAX_ENTRIES, SDK_V1,
    WEBSOCKET_V1,
};

/// Topics streamed as JSON, on channels named like the bus topics.
pub const LIVE_TOPICS: &[usize] = &[
    POSE.index,
    COMPASS.index,
    NAV.index,
    RUDDER_CMD.index,
    RUDDER_STATE.index,
    SAIL_CMD.index,
    SAIL_STATE.index,
    MOTOR_CMD.index,
    POWER.index,
    ENERGY.index,
];

/// Frame of the pool: x right across, y up along the pool, z up, metres.
pub const POOL_FRAME: &str = "pool";
/// Frame of the boat: x along the bow.
pub const BOAT_FRAME: &str = "boat";

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address is not `host:port`.
    #[error("--live '{addr}': expected host:port, e.g. 127.0.0.1:8765")]
    Address {
        /// What was given.
        addr: String,
    },
    /// The Foxglove SDK refused.
    #[error("live view on {addr}: {reason}")]
    Server {
        /// The address.
        addr: String,
        /// Why.
        reason: String,
    },
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// A pacing speed that is not a positive factor.
    #[error("--live-speed {0}: expected a positive factor (1 = real time)")]
    Speed(f64),
}

/// The pool and the course drawn in the 3D panel.
#[derive(Debug, Clone, PartialEq)]
pub struct PoolScene {
    /// Pool width (x), m.
    pub width_m: f64,
    /// Pool length (y), m.
    pub length_m: f64,
    /// Bars as line segments ((x0, y0), (x1, y1)), m.
    pub bars: Vec<((f64, f64), (f64, f64))>,
}

impl PoolScene {
    /// The 8 m x 12 m pool with the course's bars: vertical bars at `xs` across the whole
    /// length, horizontal bars at `ys` across the whole width.
    pub fn with_bars(width_m: f64, length_m: f64, xs: &[f64], ys: &[f64]) -> Self {
        let mut bars = Vec::new();
        for &x in xs {
            bars.push(((x, 0.0), (x, length_m)));
        }
        for &y in ys {
            bars.push(((0.0, y), (width_m, y)));
        }
        Self {
            width_m,
            length_m,
            bars,
        }
    }

    fn update(&self) -> SceneUpdate {
        let p = |x: f64, y: f64| Point3 { x, y, z: 0.0 };
        let color = |r, g, b, a| Some(Color { r, g, b, a });
        let (w, l) = (self.width_m, self.length_m);
        let water = CubePrimitive {
            pose: Some(pose(w / 2.0, l / 2.0, -0.03, 0.0)),
            size: Some(Vector3 {
                x: w,
                y: l,
                z: 0.05,
            }),
            color: color(0.2, 0.45, 0.8, 0.5),
        };
        let outline = LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: Some(pose(0.0, 0.0, 0.0, 0.0)),
            thickness: 0.05,
            scale_invariant: false,
            points: vec![p(0.0, 0.0), p(w, 0.0), p(w, l), p(0.0, l), p(0.0, 0.0)],
            color: color(1.0, 1.0, 1.0, 1.0),
            colors: Vec::new(),
            indices: Vec::new(),
        };
        let bars = LinePrimitive {
            r#type: line_primitive::Type::LineList as i32,
            pose: Some(pose(0.0, 0.0, 0.01, 0.0)),
            thickness: 0.04,
            scale_invariant: false,
            points: self
                .bars
                .iter()
                .flat_map(|(a, b)| [p(a.0, a.1), p(b.0, b.1)])
                .collect(),
            color: color(1.0, 0.6, 0.1, 1.0),
            colors: Vec::new(),
            indices: Vec::new(),
        };
        SceneUpdate {
            deletions: Vec::new(),
            entities: vec![SceneEntity {
                timestamp: None,
                frame_id: POOL_FRAME.into(),
                id: "pool".into(),
                lifetime: None,
                frame_locked: true,
                metadata: Vec::new(),
                arrows: Vec::new(),
                cubes: vec![water],
                spheres: Vec::new(),
                cylinders: Vec::new(),
                lines: vec![outline, bars],
                triangles: Vec::new(),
                texts: Vec::new(),
                models: Vec::new(),
            }],
        }
    }
}

/// A pose in the pool frame at (x, y, z) with the boat's compass heading (0 = +y,
/// clockwise), as a rotation about z counter-clockwise from +x.
fn pose(x: f64, y: f64, z: f64, heading_deg: f64) -> Pose {
    let yaw = (90.0 - heading_deg).to_radians();
    Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: (yaw / 2.0).sin(),
            w: (yaw / 2.0).cos(),
        }),
    }
}

fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// The SDK's server, shared with the services that send it the run's time; `None` once
/// stopped.
type SharedHandle = Arc<Mutex<Option<WebSocketServerHandle>>>;

/// The running server: the SDK's on loopback, behind the front that clients connect to.
pub struct LiveServer {
    ctx: Arc<Context>,
    handle: SharedHandle,
    front: Option<front::Front>,
    scene: PoolScene,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("port", &self.port())
            .finish()
    }
}

impl LiveServer {
    /// Starts a server on `addr` (`host:port`; port 0 picks a free one).
    pub fn start(addr: &str, scene: PoolScene) -> Result<Self, LiveError> {
        let bad = || LiveError::Address {
            addr: addr.to_string(),
        };
        let (host, port) = addr.rsplit_once(':').ok_or_else(bad)?;
        let port: u16 = port.parse().map_err(|_| bad())?;
        let host = host.trim_start_matches('[').trim_end_matches(']');
        let server_err = |reason: String| LiveError::Server {
            addr: addr.to_string(),
            reason,
        };
        let ctx = Context::new();
        let handle = WebSocketServer::new()
            .name("sailbench")
            .capabilities([Capability::Time])
            .bind("127.0.0.1", 0)
            .context(&ctx)
            .start_blocking()
            .map_err(|e| server_err(e.to_string()))?;
        let sdk = std::net::SocketAddr::from(([127, 0, 0, 1], handle.port()));
        let front = front::Front::start(host, port, sdk);
        let front = match front {
            Ok(f) => f,
            Err(e) => {
                drop(handle.stop());
                return Err(server_err(e.to_string()));
            }
        };
        Ok(Self {
            ctx,
            handle: Arc::new(Mutex::new(Some(handle))),
            front: Some(front),
            scene,
        })
    }

    /// The port the server listens on.
    pub fn port(&self) -> u16 {
        self.front.as_ref().map_or(0, |f| f.port())
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        let h = self.handle.lock().unwrap_or_else(|p| p.into_inner());
        h.as_ref().map_or(0, |h| h.client_count())
    }

    /// The service that streams a run on `node`'s bus to this server.
    pub fn service(&self, node: &Node) -> Result<LiveService, LiveError> {
        let mut taps: Vec<Box<dyn LiveTap>> = Vec::new();
        for &i in LIVE_TOPICS {
            let t = &TOPICS[i];
            let schema = serde_json::to_vec(&json_schema(t)).unwrap_or_default();
            let channel = ChannelBuilder::new(t.name)
                .schema(Schema::new(t.type_name, JSON_SCHEMA_ENCODING, schema))
                .message_encoding(JSON_MESSAGE_ENCODING)
                .context(&self.ctx)
                .build_raw()
                .map_err(|e| LiveError::Server {
                    addr: format!("port {}", self.port()),
                    reason: e.to_string(),
                })?;
            let tap: Option<Box<dyn LiveTap>> = dispatch_topic!(i, |topic| Box::new(JsonTap {
                sub: node.subscriber(topic)?,
                channel: channel.clone(),
            })
                as Box<dyn LiveTap>);
            taps.extend(tap);
        }
        Ok(LiveService {
            server: self.handle.clone(),
            taps,
            pose: node.subscriber(POSE)?,
            transform: ChannelBuilder::new("/tf").context(&self.ctx).build(),
            trajectory: ChannelBuilder::new("/trajectory")
                .context(&self.ctx)
                .build(),
            scene_channel: ChannelBuilder::new("/pool").context(&self.ctx).build(),
            scene: self.scene.update(),
            track: Vec::new(),
            last_scene_ns: None,
            last_track_ns: 0,
            last_trajectory_ns: 0,
        })
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        // No new clients, then the SDK's server closes the ones connected (their relays end).
        self.front.take();
        let h = self.handle.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some(h) = h {
            // The returned handle only waits for the shutdown; nothing to wait for here.
            drop(h.stop());
        }
    }
}

trait LiveTap: Send {
    fn forward(&mut self, now_ns: u64) -> Result<(), BusError>;
}

struct JsonTap<M: Message> {
    sub: Subscriber<M>,
    channel: Arc<RawChannel>,
}

impl<M: Message> LiveTap for JsonTap<M> {
    fn forward(&mut self, now_ns: u64) -> Result<(), BusError> {
        for m in self.sub.drain(now_ns)? {
            if let Ok(json) = serde_json::to_vec(m) {
                self.channel.log_with_meta(
                    &json,
                    PartialMetadata {
                        log_time: Some(m.header().time_ns),
                    },
                );
            }
        }
        Ok(())
    }
}

/// Streams the run to the live server each step.
pub struct LiveService {
    server: SharedHandle,
    taps: Vec<Box<dyn LiveTap>>,
    pose: Subscriber<TruePose>,
    transform: Channel<FrameTransform>,
    trajectory: Channel<PosesInFrame>,
    scene_channel: Channel<SceneUpdate>,
    scene: SceneUpdate,
    track: Vec<Pose>,
    last_scene_ns: Option<u64>,
    last_track_ns: u64,
    last_trajectory_ns: u64,
}

impl std::fmt::Debug for LiveService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveService")
            .field("track", &self.track.len())
            .finish_non_exhaustive()
    }
}

/// Trajectory points are kept every this many sim ns.
const TRACK_EVERY_NS: u64 = 200_000_000;
/// The whole trajectory is sent this often (sim ns).
const TRAJECTORY_EVERY_NS: u64 = 1_000_000_000;
/// The pool scene is sent again this often (sim ns), for clients that connect late.
const SCENE_EVERY_NS: u64 = 1_000_000_000;

impl Service for LiveService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        let meta = |t: u64| PartialMetadata { log_time: Some(t) };
        if self
            .last_scene_ns
            .is_none_or(|t| now.saturating_sub(t) >= SCENE_EVERY_NS)
        {
            self.last_scene_ns = Some(now);
            self.scene_channel.log_with_meta(&self.scene, meta(now));
        }
        for tap in &mut self.taps {
            tap.forward(now)?;
        }
        for p in self.pose.drain(now)? {
            let t = p.header.time_ns;
            let at = pose(p.x_m, p.y_m, 0.0, p.heading_deg);
            self.transform.log_with_meta(
                &FrameTransform {
                    timestamp: Some(stamp(t)),
                    parent_frame_id: POOL_FRAME.into(),
                    child_frame_id: BOAT_FRAME.into(),
                    translation: at.position,
                    rotation: at.orientation,
                },
                meta(t),
            );
            if self.track.is_empty() || t.saturating_sub(self.last_track_ns) >= TRACK_EVERY_NS {
                self.last_track_ns = t;
                self.track.push(at);
            }
        }
        if !self.track.is_empty()
            && now.saturating_sub(self.last_trajectory_ns) >= TRAJECTORY_EVERY_NS
        {
            self.last_trajectory_ns = now;
            self.trajectory.log_with_meta(
                &PosesInFrame {
                    timestamp: Some(stamp(self.last_track_ns)),
                    frame_id: POOL_FRAME.into(),
                    poses: self.track.clone(),
                },
                meta(self.last_track_ns),
            );
        }
        // The run's clock: everything above is stamped at or before it.
        let h = self.server.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(h) = h.as_ref() {
            h.broadcast_time(now);
        }
        Ok(())
    }
}
