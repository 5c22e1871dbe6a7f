//! `uas-mavlink`: MAVLink for the guards and observers of `uas-guard`, with nothing about
//! specifications in it.
//!
//! * [`frame`]: MAVLink 1 and 2 frames cut from a byte stream by a [`Framer`](frame::Framer)
//!   that counts what it drops (bad checksum, bad header, unknown message id, junk), and
//!   [`encode`](frame::encode);
//! * [`link`]: connection strings (`tcpout:`, `tcpin:`, `udpin:`, `udpout:`,
//!   `serial:PATH:BAUD`) and the transports, reader threads feeding one channel;
//! * [`policy`]: what may pass a link: MAVLink 2 signing, allow-lists of senders and message
//!   kinds, rate limits;
//! * [`telemetry`]: what the vehicle says about itself, as one typed snapshot, and the
//!   changes a controller reacts to;
//! * [`command`]: what a ground station asks for (mode, mission, parameters, arming), as one
//!   typed command;
//! * [`tlog`]: telemetry logs (`.tlog`) written and read back;
//! * [`geo`]: east/north metres around a home position;
//! * [`gcs`]: a scripted ground station (heartbeat, streams, commands with acks, modes,
//!   mission upload and clear, and the steps of a flight: arming retried until the vehicle
//!   accepts, take-off, climb, AUTO), for tests, demos and mission scripts.
//!
//! Messages are the [`mavlink`] crate's ardupilotmega dialect (which includes `common`),
//! re-exported here. Nothing here panics on network or file input.
//!
//! ```
//! use std::sync::Arc;
//! use std::time::Instant;
//! use uas_mavlink::command::{classify, Command};
//! use uas_mavlink::frame::{encode, Framer, LinkStats, MavHeader, MavMessage};
//! use uas_mavlink::mavlink::dialects::ardupilotmega::{MavModeFlag, HEARTBEAT_DATA};
//! use uas_mavlink::telemetry::{copter_mode, Telemetry};
//!
//! // A vehicle's HEARTBEAT (armed, in AUTO) and a ground station's MISSION_CLEAR_ALL, on one
//! // byte stream with some noise between them.
//! let vehicle = MavHeader { system_id: 1, component_id: 1, sequence: 0 };
//! let gcs = MavHeader { system_id: 255, component_id: 190, sequence: 0 };
//! let heartbeat = HEARTBEAT_DATA {
//!     custom_mode: copter_mode::AUTO,
//!     base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
//!         | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
//!     ..Default::default()
//! };
//! let mut bytes = encode(vehicle, &MavMessage::HEARTBEAT(heartbeat));
//! bytes.extend_from_slice(b"noise");
//! bytes.extend(encode(gcs, &MavMessage::MISSION_CLEAR_ALL(Default::default())));
//!
//! let stats = Arc::new(LinkStats::default());
//! let mut framer = Framer::new(stats.clone());
//! framer.push(&bytes);
//! let mut telemetry = Telemetry::new(1);
//! let mut commands = Vec::new();
//! while let Some(frame) = framer.next_frame() {
//!     let Some(msg) = &frame.message else { continue };
//!     if frame.header.system_id == 1 {
//!         telemetry.update(&frame.header, msg, Instant::now());
//!     } else if let Some(c) = classify(msg) {
//!         commands.push(c);
//!     }
//! }
//! assert!(telemetry.armed);
//! assert_eq!(telemetry.mode, Some(copter_mode::AUTO));
//! assert_eq!(commands, [Command::MissionClear]);
//! let counted = stats.snapshot();
//! assert_eq!((counted.frames, counted.junk_bytes), (2, 5));
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod command;
pub mod frame;
pub mod gcs;
pub mod geo;
pub mod link;
pub mod policy;
pub mod telemetry;
pub mod tlog;

/// The `mavlink` crate (ardupilotmega dialect), for message and enum types.
pub use mavlink;
