#!/usr/bin/env python3
"""Writes the seeds of the guard_frames fuzz target into fuzz/seeds/guard_frames/, and its
dictionary fuzz/mavlink.dict.

The frames come from pymavlink (an implementation independent of ours, ardupilotmega
dialect): MAVLink 2 and MAVLink 1 frames of HEARTBEAT, COMMAND_LONG (arm, takeoff, set mode,
RTL), COMMAND_INT, SET_MODE, MISSION_COUNT, MISSION_ITEM_INT, MISSION_CLEAR_ALL, PARAM_SET,
GLOBAL_POSITION_INT, SYS_STATUS, STATUSTEXT, MISSION_CURRENT and COMMAND_ACK, and MAVLink 2
frames signed with the target's test key (bytes 0..31, link id 1, increasing timestamps).

A seed is what the target reads: one byte whose low 4 bits are the number of cuts C, then C
little-endian u16 cut offsets, then the byte stream (see fuzz_targets/guard_frames.rs).
Seeds: each frame alone, signed and unsigned streams, MAVLink 1 and 2 mixed, a frame after
garbage, and one stream cut at several points.

The dictionary: the start markers 0xFD and 0xFE, MAVLink 2 and 1 header prefixes (with the
signed flag and a bad one), message ids (3 bytes), command ids, floats the guard tests
(21196.0, the force-disarm magic; NaN; inf), a signature's link id and timestamp, and whole
small frames (at most 64 bytes, libFuzzer's limit for an entry).
"""
import hashlib
import os
import pathlib
import struct

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import ardupilotmega as m  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parent / "seeds" / "guard_frames"
KEY = bytes(range(32))  # the key of the target's policy


def messages():
    return [
        m.MAVLink_heartbeat_message(6, 8, 192, 0, 4, 3),  # GCS heartbeat
        m.MAVLink_heartbeat_message(2, 3, 0x81 | 0x40, 4, 4, 3),  # copter, armed, GUIDED
        m.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),  # arm
        m.MAVLink_command_long_message(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0),  # force disarm
        m.MAVLink_command_long_message(1, 1, 22, 0, 0, 0, 0, 0, 0, 0, 20),  # takeoff 20 m
        m.MAVLink_command_long_message(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0),  # DO_SET_MODE RTL
        m.MAVLink_command_long_message(1, 1, 20, 0, 0, 0, 0, 0, 0, 0, 0),  # RTL
        m.MAVLink_command_int_message(1, 1, 6, 176, 0, 0, 1, 4, 0, 0, 0, 0, 0),
        m.MAVLink_set_mode_message(1, 1, 3),  # base_mode 1 (custom mode flag): AUTO
        m.MAVLink_mission_count_message(1, 1, 5, 0),
        m.MAVLink_mission_item_int_message(1, 1, 0, 6, 16, 0, 1, 0, 0, 0, 0,
                                           -353632620, 1491652370, 20.0, 0),
        m.MAVLink_mission_clear_all_message(1, 1, 0),
        m.MAVLink_mission_set_current_message(1, 1, 2),
        m.MAVLink_param_set_message(1, 1, b"FENCE_ENABLE", 0.0, 9),
        m.MAVLink_global_position_int_message(1000, -353632620, 1491652370, 600000, 20000,
                                              100, -50, 0, 9000),
        m.MAVLink_sys_status_message(0, 0, 0, 500, 12600, 1500, 80, 0, 0, 0, 0, 0, 0),
        m.MAVLink_statustext_message(4, b"PreArm: Need 3D Fix"),
        m.MAVLink_mission_current_message(2),
        m.MAVLink_command_ack_message(400, 0),
    ]


def packer(sysid, compid, signed=False, v1=False):
    mav = m.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if signed:
        mav.signing.secret_key = KEY
        mav.signing.link_id = 1
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = 1_000_000

    def pack(msg):
        b = msg.pack(mav, force_mavlink1=v1)
        mav.seq = (mav.seq + 1) % 256
        return b

    return pack


def seed(stream, cuts=()):
    return bytes([len(cuts)]) + b"".join(struct.pack("<H", c) for c in cuts) + stream


seeds = []
v2 = packer(255, 190)
v2s = packer(255, 190, signed=True)
v1 = packer(255, 190, v1=True)
ap = packer(1, 1)  # the autopilot, for telemetry
for msg in messages():
    seeds.append(seed(v2(msg)))
    seeds.append(seed(v2s(msg)))
    try:
        seeds.append(seed(v1(msg)))
    except Exception:
        pass  # a MAVLink 2 only message
    seeds.append(seed(ap(msg)))
stream2 = b"".join(v2(msg) for msg in messages())
streams = b"".join(v2s(msg) for msg in messages())
mixed = b"".join((v1 if i % 2 else v2)(msg) for i, msg in enumerate(messages()[:10]))
seeds.append(seed(stream2))
seeds.append(seed(streams))
seeds.append(seed(mixed))
seeds.append(seed(b"\x00garbage\xfd\x01\xfe\x05" + v2(messages()[0]) + b"\xff" * 7 + v1(messages()[8])))
seeds.append(seed(stream2, cuts=(1, 9, 10, 30, 31, 100, 250)))
seeds.append(seed(streams, cuts=(5, 12, 33, 34, 35, 200, 400, 401)))

OUT.mkdir(parents=True, exist_ok=True)
for s in seeds:
    (OUT / hashlib.sha1(s).hexdigest()).write_bytes(s)
print("guard_frames", len(list(OUT.iterdir())))


# The dictionary.
def q(b):
    return '"' + ''.join('\\x%02X' % c for c in b) + '"'


lines = [
    "# libFuzzer dictionary for guard_frames: MAVLink 1 and 2 start markers, headers",
    "# (incompatibility flags: 0x01 signed), message ids, command ids, a signature's",
    "# link id and timestamp, and whole small frames (written by fuzz/mavlink_seeds.py).",
]
ent = []
ent += [b"\xfd", b"\xfe", b"\xfd\x00", b"\xfe\x00", b"\xfd\xff", b"\xfe\xff"]
ent += [b"\xfd\x09\x00\x00", b"\xfd\x09\x01\x00", b"\xfd\x21\x00\x00", b"\xfd\x21\x01\x00",
        b"\xfd\x00\x02\x00", b"\xfe\x09\x00", b"\xfe\x21\x00"]
for mid in [0, 1, 11, 20, 22, 23, 24, 28, 33, 39, 42, 43, 44, 45, 47, 73, 75, 76, 77, 147, 253,
            256, 300, 0xFFFFFF]:
    ent.append(struct.pack("<I", mid)[:3])
for cmd in [400, 22, 176, 20, 21, 300, 224]:
    ent.append(struct.pack("<H", cmd))
ent += [struct.pack("<f", x) for x in (21196.0, 1.0, float("nan"), float("inf"))]
ent += [b"\xff\xbe", b"\x01\x01", b"\x01" + struct.pack("<Q", 1_000_000)[:6]]
mav = m.MAVLink(None, srcSystem=255, srcComponent=190)
for msg in [messages()[0], messages()[8], messages()[9], messages()[2]]:
    ent.append(msg.pack(mav))
    ent.append(msg.pack(mav, force_mavlink1=True))
ent.append(packer(255, 190, signed=True)(messages()[0]))
assert all(len(e) <= 64 for e in ent), [len(e) for e in ent]
(OUT.parent.parent / "mavlink.dict").write_text("\n".join(lines + [q(e) for e in ent]) + "\n")
print("mavlink.dict", len(ent))
