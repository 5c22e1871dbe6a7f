//! The example's ground station and attacker: the library's scripted ground station
//! ([`uas_mavlink::gcs`]) under the names the example and the tests use.

#![allow(unused_imports)]

pub use uas_mavlink::gcs::{Deadline, GcsError, GroundStation as Client, MissionItem as Item};
