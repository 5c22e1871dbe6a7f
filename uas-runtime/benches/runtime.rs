//! Runtime measurements: the framer's throughput, the cost of one Example 1 runner tick, and
//! the latency a guard adds to a command (ack round trip through the guard vs. direct, against
//! the simulated vehicle on loopback).
//!
//! `cargo bench -p uas-runtime --bench runtime`

#[path = "../examples/secure_patrol/client.rs"]
mod client;
#[path = "../examples/secure_patrol/example1.rs"]
mod example1;

use std::hint::black_box;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use uas_runtime::guard::{Guard, GuardConfig};
use uas_runtime::link::mavlink::ardupilotmega::*;
use uas_runtime::link::{encode, Endpoint, Framer, LinkStats, MavHeader, MavMessage};
use uas_runtime::runner::{Observation, SafeAction};
use uas_runtime::sim::{SimConfig, SimHandle};
use uas_runtime::telemetry::{copter_mode, Telemetry};
use uas_runtime::zones::ZoneMap;

fn framer() {
    let h = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    let msgs = [
        MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            lat: -353632610,
            lon: 1491652300,
            relative_alt: 20_000,
            ..Default::default()
        }),
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            param1: 1.0,
            param2: 6.0,
            ..Default::default()
        }),
        MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            x: -353632610,
            y: 1491652300,
            z: 20.0,
            seq: 3,
            ..Default::default()
        }),
    ];
    let mut stream = Vec::new();
    let n = 200_000;
    for i in 0..n {
        stream.extend_from_slice(&encode(h, &msgs[i % msgs.len()]));
    }
    let mut best = f64::MAX;
    for _ in 0..5 {
        let mut f = Framer::new(Arc::new(LinkStats::default()));
        let t = Instant::now();
        let mut got = 0;
        for chunk in stream.chunks(4096) {
            f.push(chunk);
            while let Some(fr) = f.next_frame() {
                black_box(&fr);
                got += 1;
            }
        }
        assert_eq!(got, n);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "framer: {n} frames ({:.1} MB) in {:.1} ms: {:.2} M frames/s, {:.0} ns/frame (best of 5)",
        stream.len() as f64 / 1e6,
        best * 1e3,
        n as f64 / best / 1e6,
        best / n as f64 * 1e9
    );
}

fn runner_tick() {
    let mut r = example1::Example1::runner(SafeAction::Rtl);
    let tel = Telemetry::new(1);
    let zones = ZoneMap::from_toml(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../examples/secure_patrol.toml"
        ))
        .unwrap(),
    )
    .unwrap();
    let n = 200_000u64;
    let t = Instant::now();
    for i in 0..n {
        let obs = Observation {
            tick: i,
            elapsed: Duration::ZERO,
            telemetry: &tel,
            zones: &zones,
            commands: &[],
            events: &[],
            in_path: true,
        };
        black_box(r.tick(black_box(&obs)));
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "runner: Example 1 tick (monitor + actuator + bindings + trace record, no position): {:.2} us",
        dt / n as f64 * 1e6
    );
}

fn latency(c: &mut client::Client, n: usize) -> Vec<f64> {
    let mut v = Vec::new();
    for i in 0..n {
        let m = if i % 2 == 0 {
            copter_mode::LOITER
        } else {
            copter_mode::GUIDED
        };
        let t = Instant::now();
        let r = c.set_mode(m);
        assert_eq!(r, Some(MavResult::MAV_RESULT_ACCEPTED));
        v.push(t.elapsed().as_secs_f64() * 1e3);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v
}

fn guard_latency() {
    let sim = SimHandle::spawn(SimConfig {
        gps_delay_s: 0.0,
        ..SimConfig::default()
    })
    .unwrap();
    let zones = ZoneMap {
        home: SimConfig::default().home,
        zones: vec![],
    };
    let guard = Guard::new(
        GuardConfig::default(),
        example1::Example1::runner(SafeAction::Rtl),
        zones,
        &sim.endpoint(0).unwrap(),
        &[Endpoint::TcpIn("127.0.0.1:0".into())],
    )
    .unwrap();
    let gcs = Endpoint::TcpOut(guard.gcs_addr(0).unwrap().to_string());
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let h = std::thread::spawn(move || guard.run(&s, Some(Duration::from_secs(120))));
    let mut through = client::Client::connect(&gcs, 255, 190).unwrap();
    assert!(through.wait(Duration::from_secs(10), |t| t.heartbeats > 0));
    let mut direct = client::Client::connect(&sim.endpoint(1).unwrap(), 255, 191).unwrap();
    assert!(direct.wait(Duration::from_secs(10), |t| t.heartbeats > 0));
    let n = 40;
    let d = latency(&mut direct, n);
    let g = latency(&mut through, n);
    let q = |v: &[f64], p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    println!(
        "command ack round trip, {n} DO_SET_MODE each (simulated vehicle loop: 20 ms; guard tick: 100 ms):"
    );
    println!(
        "  direct:        median {:.1} ms, p90 {:.1} ms, max {:.1} ms",
        q(&d, 0.5),
        q(&d, 0.9),
        q(&d, 1.0)
    );
    println!(
        "  through guard: median {:.1} ms, p90 {:.1} ms, max {:.1} ms",
        q(&g, 0.5),
        q(&g, 0.9),
        q(&g, 1.0)
    );
    stop.store(true, Ordering::Relaxed);
    let rep = h.join().unwrap();
    assert_eq!(rep.forwarded.len(), n);
}

fn main() {
    framer();
    runner_tick();
    guard_latency();
}
