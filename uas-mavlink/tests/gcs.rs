//! The scripted ground station against a minimal vehicle on loopback written here from the
//! MAVLink protocol (not the built-in simulated copter): heartbeats, a command with its ack, a
//! mode change, a mission upload answered item by item, a refused clear, and a vehicle that
//! never answers (every wait times out).

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::Duration;

use uas_mavlink::frame::{encode, Framer, LinkStats, MavHeader, MavMessage};
use uas_mavlink::gcs::{GcsError, GroundStation, MissionItem};
use uas_mavlink::geo::LocalFrame;
use uas_mavlink::link::Endpoint;
use uas_mavlink::mavlink::dialects::ardupilotmega::*;
use uas_mavlink::telemetry::copter_mode;

/// What the vehicle received, by kind.
#[derive(Default)]
struct Seen {
    heartbeats: u32,
    commands: Vec<(MavCmd, f32, f32)>,
    items: Vec<(u16, MavCmd, i32, i32)>,
}

/// A vehicle: answers with heartbeats, COMMAND_ACK (accepted, or `answer = false`: nothing),
/// the upload protocol (MISSION_REQUEST_INT per item, then MISSION_ACK accepted) and refuses
/// MISSION_CLEAR_ALL with MAV_MISSION_ERROR, as ArduCopter does in AUTO.
fn vehicle(answer: bool) -> (Endpoint, Arc<Mutex<Seen>>, Arc<AtomicBool>) {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let ep = Endpoint::TcpOut(l.local_addr().unwrap().to_string());
    let seen = Arc::new(Mutex::new(Seen::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let (s2, st) = (seen.clone(), stop.clone());
    thread::spawn(move || {
        let (mut sock, _) = l.accept().unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        let mut framer = Framer::new(Arc::new(LinkStats::default()));
        let mut seq = 0u8;
        let mut send = |sock: &mut TcpStream, m: &MavMessage| {
            let h = MavHeader {
                system_id: 1,
                component_id: 1,
                sequence: seq,
            };
            seq = seq.wrapping_add(1);
            let _ = sock.write_all(&encode(h, m));
        };
        let mut count = 0u16;
        let mut buf = [0u8; 4096];
        let mut tick = 0u32;
        while !st.load(Ordering::Relaxed) {
            tick += 1;
            if tick % 10 == 1 {
                send(
                    &mut sock,
                    &MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                        custom_mode: copter_mode::AUTO,
                        mavtype: MavType::MAV_TYPE_QUADROTOR,
                        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                        system_status: MavState::MAV_STATE_STANDBY,
                        mavlink_version: 3,
                    }),
                );
            }
            match sock.read(&mut buf) {
                Ok(0) => return,
                Ok(n) => framer.push(&buf[..n]),
                Err(_) => continue,
            }
            while let Some(f) = framer.next_frame() {
                let Some(m) = f.message else { continue };
                let mut s = s2.lock().unwrap();
                match m {
                    MavMessage::HEARTBEAT(_) => s.heartbeats += 1,
                    MavMessage::COMMAND_LONG(c) => {
                        s.commands.push((c.command, c.param1, c.param2));
                        if answer {
                            send(
                                &mut sock,
                                &MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                                    command: c.command,
                                    result: MavResult::MAV_RESULT_ACCEPTED,
                                    target_system: 255,
                                    target_component: 190,
                                    ..Default::default()
                                }),
                            );
                        }
                    }
                    MavMessage::MISSION_COUNT(c) if answer => {
                        count = c.count;
                        s.items.clear();
                        send(
                            &mut sock,
                            &MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                                seq: 0,
                                target_system: 255,
                                target_component: 190,
                                ..Default::default()
                            }),
                        );
                    }
                    MavMessage::MISSION_ITEM_INT(i) if answer => {
                        s.items.push((i.seq, i.command, i.x, i.y));
                        let next = i.seq + 1;
                        let reply = if next < count {
                            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                                seq: next,
                                target_system: 255,
                                target_component: 190,
                                ..Default::default()
                            })
                        } else {
                            MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                                target_system: 255,
                                target_component: 190,
                                mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
                                ..Default::default()
                            })
                        };
                        send(&mut sock, &reply);
                    }
                    MavMessage::MISSION_CLEAR_ALL(_) if answer => send(
                        &mut sock,
                        &MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                            target_system: 255,
                            target_component: 190,
                            mavtype: MavMissionResult::MAV_MISSION_ERROR,
                            ..Default::default()
                        }),
                    ),
                    _ => {}
                }
            }
        }
    });
    (ep, seen, stop)
}

#[test]
fn the_ground_station_flies_the_protocol() {
    let (ep, seen, stop) = vehicle(true);
    let mut gs = GroundStation::connect(&ep, 255, 190).unwrap();
    assert!(gs.wait(Duration::from_secs(5), |t| t.heartbeats > 0));
    assert_eq!(gs.telemetry.mode, Some(copter_mode::AUTO));
    assert_eq!(
        gs.set_mode(copter_mode::GUIDED),
        Some(MavResult::MAV_RESULT_ACCEPTED)
    );
    let arm = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let r = gs.command(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        arm,
        Duration::from_secs(2),
    );
    assert_eq!(r, Some(MavResult::MAV_RESULT_ACCEPTED));
    let home = LocalFrame {
        lat: -35.363261,
        lon: 149.165230,
    };
    let items = [
        MissionItem::takeoff(20.0),
        MissionItem::waypoint(-35.3629, 149.1652, 20.0),
        MissionItem::jump(2, -1),
    ];
    assert_eq!(
        gs.upload(home, &items),
        Some(MavMissionResult::MAV_MISSION_ACCEPTED)
    );
    assert_eq!(gs.clear(), Some(MavMissionResult::MAV_MISSION_ERROR));
    // The GCS heartbeat goes out every second (one sent before the link is up may be lost).
    gs.pump(Duration::from_millis(1100));
    stop.store(true, Ordering::Relaxed);
    let s = seen.lock().unwrap();
    assert!(s.heartbeats >= 1, "the GCS heartbeat");
    assert_eq!(
        s.commands[..2],
        [
            (MavCmd::MAV_CMD_DO_SET_MODE, 1.0, copter_mode::GUIDED as f32),
            (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)
        ]
    );
    // Home first, then the items in order, positions in 1e-7 degrees.
    let got: Vec<(u16, MavCmd)> = s.items.iter().map(|i| (i.0, i.1)).collect();
    assert_eq!(
        got,
        [
            (0, MavCmd::MAV_CMD_NAV_WAYPOINT),
            (1, MavCmd::MAV_CMD_NAV_TAKEOFF),
            (2, MavCmd::MAV_CMD_NAV_WAYPOINT),
            (3, MavCmd::MAV_CMD_DO_JUMP)
        ]
    );
    assert_eq!((s.items[2].2, s.items[2].3), (-353629000, 1491652000));
}

#[test]
fn a_silent_vehicle_times_every_wait_out() {
    let (ep, _seen, stop) = vehicle(false);
    let mut gs = GroundStation::connect(&ep, 255, 190).unwrap();
    assert!(!gs.wait(Duration::from_millis(300), |t| t.position.is_some()));
    let arm = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let t = std::time::Instant::now();
    let r = gs.command(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        arm,
        Duration::from_millis(300),
    );
    assert_eq!(r, None);
    assert!(t.elapsed() < Duration::from_secs(5));
    assert_eq!(gs.clear(), None);
    let home = LocalFrame { lat: 0.0, lon: 0.0 };
    assert_eq!(gs.upload(home, &[MissionItem::takeoff(10.0)]), None);
    stop.store(true, Ordering::Relaxed);
}

#[test]
fn the_steps_of_a_flight_send_their_commands_and_time_out_on_a_silent_vehicle() {
    let (ep, seen, stop) = vehicle(true);
    let mut gs = GroundStation::connect(&ep, 255, 190).unwrap();
    assert!(gs.wait(Duration::from_secs(5), |t| t.heartbeats > 0));
    gs.arm(Duration::from_secs(5)).expect("armed");
    // The vehicle reports AUTO: the take-off switches to GUIDED first.
    gs.takeoff(15.0).expect("take-off");
    gs.start_mission().expect("AUTO");
    gs.disarm(true).expect("disarmed");
    stop.store(true, Ordering::Relaxed);
    assert_eq!(
        seen.lock().unwrap().commands,
        [
            (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
            (MavCmd::MAV_CMD_DO_SET_MODE, 1.0, copter_mode::GUIDED as f32),
            (MavCmd::MAV_CMD_NAV_TAKEOFF, 0.0, 0.0),
            (MavCmd::MAV_CMD_DO_SET_MODE, 1.0, copter_mode::AUTO as f32),
            (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 21196.0),
        ]
    );

    // A vehicle that sends heartbeats and answers nothing.
    let (ep, seen, stop) = vehicle(false);
    let mut gs = GroundStation::connect(&ep, 255, 190).unwrap();
    assert!(gs.wait(Duration::from_secs(5), |t| t.heartbeats > 0));
    let t = std::time::Instant::now();
    let attempts = match gs.arm(Duration::from_millis(2500)) {
        Err(GcsError::NoAnswer { command, attempts }) => {
            assert_eq!(command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
            attempts
        }
        other => panic!("a silent vehicle: {other:?}"),
    };
    assert!(t.elapsed() < Duration::from_secs(6), "{:?}", t.elapsed());
    match gs.climb_to(10.0, Duration::from_millis(200)) {
        Err(GcsError::AltitudeNotReached { alt_m, reached_m }) => {
            assert_eq!((alt_m, reached_m), (10.0, None));
        }
        other => panic!("no position: {other:?}"),
    }
    stop.store(true, Ordering::Relaxed);
    assert_eq!(seen.lock().unwrap().commands.len(), attempts as usize);
}
