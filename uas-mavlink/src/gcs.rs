//! A scripted ground station on [`crate::link`]: what a test, a demo or a mission script needs
//! to fly an ArduCopter (or the built-in simulated one) without a GCS program. It keeps a
//! [`Telemetry`] snapshot, sends a GCS HEARTBEAT every second, asks for the data streams, and
//! does commands with their acks (`COMMAND_LONG` / `COMMAND_ACK`), mode changes, and the
//! mission protocol (upload with MISSION_COUNT and the vehicle's MISSION_REQUEST(_INT),
//! clear). Nothing here panics on what the vehicle sends; every wait has a timeout.
//!
//! ```no_run
//! use std::time::Duration;
//! use uas_mavlink::gcs::{GroundStation, MissionItem};
//! use uas_mavlink::geo::LocalFrame;
//! use uas_mavlink::mavlink::dialects::ardupilotmega::{MavCmd, MavMissionResult, MavResult};
//! use uas_mavlink::telemetry::copter_mode;
//!
//! let mut gs = GroundStation::connect(&"tcpout:127.0.0.1:5760".parse().unwrap(), 255, 190)?;
//! assert!(gs.wait(Duration::from_secs(30), |t| t.heartbeats > 0 && t.position.is_some()));
//! let home = LocalFrame { lat: -35.363261, lon: 149.165230 };
//! let items = [MissionItem::takeoff(20.0), MissionItem::waypoint(-35.3629, 149.1652, 20.0)];
//! assert_eq!(gs.upload(home, &items), Some(MavMissionResult::MAV_MISSION_ACCEPTED));
//! assert_eq!(gs.set_mode(copter_mode::GUIDED), Some(MavResult::MAV_RESULT_ACCEPTED));
//! let arm = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
//! let r = gs.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, arm, Duration::from_secs(2));
//! # Ok::<(), uas_mavlink::link::LinkError>(())
//! ```

use std::collections::VecDeque;
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant};

use crate::frame::{MavHeader, MavMessage};
use crate::geo::LocalFrame;
use crate::link::{Endpoint, Link, LinkError, LinkEvent};
use crate::mavlink::dialects::ardupilotmega::*;
use crate::telemetry::Telemetry;

/// A mission item to upload: a MAV_CMD at a position (altitude above home).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionItem {
    /// The command.
    pub cmd: MavCmd,
    /// param1..param4.
    pub params: [f32; 4],
    /// Latitude, longitude (degrees), altitude above home (m).
    pub at: (f64, f64, f32),
}

impl MissionItem {
    /// A waypoint.
    pub fn waypoint(lat: f64, lon: f64, alt: f32) -> MissionItem {
        MissionItem {
            cmd: MavCmd::MAV_CMD_NAV_WAYPOINT,
            params: [0.0; 4],
            at: (lat, lon, alt),
        }
    }
    /// A take-off item.
    pub fn takeoff(alt: f32) -> MissionItem {
        MissionItem {
            cmd: MavCmd::MAV_CMD_NAV_TAKEOFF,
            params: [0.0; 4],
            at: (0.0, 0.0, alt),
        }
    }
    /// A jump back to item `seq`, `repeat` times (-1: forever).
    pub fn jump(seq: u16, repeat: i32) -> MissionItem {
        MissionItem {
            cmd: MavCmd::MAV_CMD_DO_JUMP,
            params: [seq as f32, repeat as f32, 0.0, 0.0],
            at: (0.0, 0.0, 0.0),
        }
    }
}

/// A scripted ground station on one link.
#[derive(Debug)]
pub struct GroundStation {
    link: Link,
    rx: Receiver<LinkEvent>,
    /// What the vehicle reported.
    pub telemetry: Telemetry,
    acks: VecDeque<COMMAND_ACK_DATA>,
    mission_acks: VecDeque<MavMissionResult>,
    requests: VecDeque<u16>,
    /// STATUSTEXTs received.
    pub texts: Vec<String>,
    last_hb: Option<Instant>,
    last_streams: Option<Instant>,
}

impl GroundStation {
    /// Connects to the vehicle (system 1, component 1) as `system_id` / `component_id`
    /// (a ground station is usually 255 / 190).
    pub fn connect(
        ep: &Endpoint,
        system_id: u8,
        component_id: u8,
    ) -> Result<GroundStation, LinkError> {
        Self::connect_with(
            ep,
            system_id,
            component_id,
            crate::link::LinkOptions::default(),
        )
    }

    /// Connects like [`GroundStation::connect`] and signs every frame it sends with `key`
    /// (MAVLink 2 signing, link id `link_id`), as a ground station with signing set up does.
    pub fn connect_signed(
        ep: &Endpoint,
        system_id: u8,
        component_id: u8,
        key: crate::policy::SigningKey,
        link_id: u8,
    ) -> Result<GroundStation, LinkError> {
        let options = crate::link::LinkOptions {
            signer: Some(crate::policy::Signer::new(key, link_id)),
            ..Default::default()
        };
        Self::connect_with(ep, system_id, component_id, options)
    }

    fn connect_with(
        ep: &Endpoint,
        system_id: u8,
        component_id: u8,
        options: crate::link::LinkOptions,
    ) -> Result<GroundStation, LinkError> {
        let (tx, rx) = mpsc::channel();
        let header = MavHeader {
            system_id: u32::from(system_id),
            component_id,
            sequence: 0,
        };
        let link = Link::open_with(ep, 0, header, tx, options)?;
        Ok(GroundStation {
            link,
            rx,
            telemetry: Telemetry::new(1),
            acks: VecDeque::new(),
            mission_acks: VecDeque::new(),
            requests: VecDeque::new(),
            texts: Vec::new(),
            last_hb: None,
            last_streams: None,
        })
    }

    /// Sends one message.
    pub fn send(&self, m: &MavMessage) {
        self.link.send(m);
    }

    /// Sends raw bytes (for malformed-frame tests).
    pub fn send_raw(&self, b: &[u8]) {
        self.link.send_raw(b);
    }

    /// Handles traffic for `d`: heartbeats out (1 Hz), the stream request (REQUEST_DATA_STREAM,
    /// which ArduPilot answers with its `SRx_` rates; deprecated in the dialect, still what
    /// ArduPilot serves), telemetry, acks, mission requests and STATUSTEXTs in.
    #[allow(deprecated)]
    pub fn pump(&mut self, d: Duration) {
        let end = Instant::now() + d;
        loop {
            let now = Instant::now();
            if self
                .last_hb
                .is_none_or(|t| now - t >= Duration::from_secs(1))
            {
                self.last_hb = Some(now);
                self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                    custom_mode: 0,
                    mavtype: MavType::MAV_TYPE_GCS,
                    autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                    base_mode: MavModeFlag::empty(),
                    system_status: MavState::MAV_STATE_ACTIVE,
                    mavlink_version: 3,
                }));
            }
            let every = if self.telemetry.position.is_none() {
                1
            } else {
                10
            };
            if self.telemetry.heartbeats > 0
                && self
                    .last_streams
                    .is_none_or(|t| now - t >= Duration::from_secs(every))
            {
                self.last_streams = Some(now);
                self.send(&MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
                    req_message_rate: 10,
                    target_system: 1,
                    target_component: 1,
                    req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
                    start_stop: 1,
                }));
            }
            if now >= end {
                return;
            }
            let left = (end - now).min(Duration::from_millis(100));
            match self.rx.recv_timeout(left) {
                Ok(LinkEvent::Frame { frame, .. }) => {
                    let Some(m) = frame.message else { continue };
                    self.telemetry.update(&frame.header, &m, Instant::now());
                    match m {
                        MavMessage::COMMAND_ACK(a) => self.acks.push_back(a),
                        MavMessage::MISSION_ACK(a) => self.mission_acks.push_back(a.mavtype),
                        MavMessage::MISSION_REQUEST_INT(r) => self.requests.push_back(r.seq),
                        MavMessage::MISSION_REQUEST(r) => self.requests.push_back(r.seq),
                        MavMessage::STATUSTEXT(s) => self.texts.push(
                            String::from_utf8_lossy(&s.text[..])
                                .trim_end_matches('\0')
                                .to_string(),
                        ),
                        _ => {}
                    }
                }
                Ok(_) => {}
                Err(_) => {}
            }
        }
    }

    /// Waits until `cond` holds for the telemetry; `false` at the timeout.
    pub fn wait(&mut self, timeout: Duration, cond: impl Fn(&Telemetry) -> bool) -> bool {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if cond(&self.telemetry) {
                return true;
            }
            self.pump(Duration::from_millis(50));
        }
        cond(&self.telemetry)
    }

    /// Sends a COMMAND_LONG and waits for its ack (`None` at the timeout).
    pub fn command(&mut self, cmd: MavCmd, p: [f32; 7], timeout: Duration) -> Option<MavResult> {
        self.acks.retain(|a| a.command != cmd);
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command: cmd,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }));
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(i) = self.acks.iter().position(|a| a.command == cmd) {
                return self.acks.remove(i).map(|a| a.result);
            }
            self.pump(Duration::from_millis(20));
        }
        None
    }

    /// Sets ArduCopter's custom mode with DO_SET_MODE.
    pub fn set_mode(&mut self, mode: u32) -> Option<MavResult> {
        self.command(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [1.0, mode as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
            Duration::from_secs(2),
        )
    }

    /// Clears the mission; the MISSION_ACK's result.
    pub fn clear(&mut self) -> Option<MavMissionResult> {
        self.mission_acks.clear();
        self.send(&MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }));
        self.wait_mission_ack(Duration::from_secs(3))
    }

    fn wait_mission_ack(&mut self, timeout: Duration) -> Option<MavMissionResult> {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(a) = self.mission_acks.pop_front() {
                return Some(a);
            }
            self.pump(Duration::from_millis(20));
        }
        None
    }

    /// Uploads a mission (item 0 is home, sent as given); the final MISSION_ACK's result.
    pub fn upload(&mut self, home: LocalFrame, items: &[MissionItem]) -> Option<MavMissionResult> {
        self.mission_acks.clear();
        self.requests.clear();
        let mut all = vec![MissionItem::waypoint(home.lat, home.lon, 0.0)];
        all.extend_from_slice(items);
        self.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: all.len() as u16,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }));
        let end = Instant::now() + Duration::from_secs(10);
        while Instant::now() < end {
            if let Some(a) = self.mission_acks.pop_front() {
                return Some(a);
            }
            if let Some(seq) = self.requests.pop_front() {
                let Some(it) = all.get(seq as usize) else {
                    continue;
                };
                self.send(&MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                    param1: it.params[0],
                    param2: it.params[1],
                    param3: it.params[2],
                    param4: it.params[3],
                    x: (it.at.0 * 1e7).round() as i32,
                    y: (it.at.1 * 1e7).round() as i32,
                    z: it.at.2,
                    seq,
                    command: it.cmd,
                    target_system: 1,
                    target_component: 1,
                    frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                    current: 0,
                    autocontinue: 1,
                    mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                }));
            }
            self.pump(Duration::from_millis(20));
        }
        None
    }
}
