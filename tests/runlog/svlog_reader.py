#!/usr/bin/python3
"""Reference reader of svnav run logs (docs/runlog.md), Python standard library only.

    svlog_reader.py RUN_DIR            prints one JSON object: manifest summary, every record's
                                       fields (images as codec/size, raw images with a sample
                                       sum), corrupt ranges, tail, closed_cleanly

Use it as a starting point for your own tools: parse() yields (offset, type, payload) for every
intact record and reports damage the way the C++ RunLogReader does (resync on corruption, stop
at a truncated tail).
"""
import json
import os
import struct
import sys
import zlib

SYNC = b"\xa5SVR"
HEADER = 20
TYPES = {1: "frame", 2: "odometry", 3: "status", 4: "event", 0x7FFF: "end"}


def valid_header(data, at):
    """(type, length, payload_crc) when a valid record header starts at `at`, else None."""
    if data[at:at + 4] != SYNC or at + HEADER > len(data):
        return None
    rtype, _flags, length, pcrc, hcrc = struct.unpack_from("<HHIII", data, at + 4)
    if zlib.crc32(data[at:at + 16]) != hcrc or length > 256 << 20:
        return None
    return rtype, length, pcrc


def intact(data, at, header):
    end = at + HEADER + header[1]
    return end <= len(data) and zlib.crc32(data[at + HEADER:end]) == header[2]


def parse(data, report):
    if data[:8] != b"SVNAVLOG"[:len(data[:8])]:
        raise ValueError("not a svnav records file (bad magic)")
    if len(data) < 16:
        report["tail"] = {"offset": 0, "bytes": len(data), "reason": "truncated file header"}
        return
    version, pos = struct.unpack_from("<II", data, 8)
    if version != 1:
        raise ValueError("unsupported records format version %d" % version)
    while pos < len(data):
        left = len(data) - pos
        header = valid_header(data, pos) if left >= HEADER else None
        if left < HEADER:
            report["tail"] = {"offset": pos, "bytes": left, "reason": "truncated record header"}
            return
        if header and HEADER + header[1] > left:
            report["tail"] = {"offset": pos, "bytes": left, "reason": "truncated record"}
            return
        if header and intact(data, pos, header):
            yield pos, header[0], data[pos + HEADER:pos + HEADER + header[1]]
            pos += HEADER + header[1]
            continue
        # Resync: next sync word with a valid header whose record is intact or runs to the end.
        reason = "payload CRC mismatch" if header else "invalid record header"
        q = data.find(SYNC, pos + 1)
        while q >= 0:
            h = valid_header(data, q)
            if h and (q + HEADER + h[1] > len(data) or intact(data, q, h)):
                break
            q = data.find(SYNC, q + 1)
        if q < 0:
            report["tail"] = {"offset": pos, "bytes": len(data) - pos, "reason": reason}
            return
        report["corrupt"].append({"offset": pos, "bytes": q - pos, "reason": reason})
        pos = q


class Fields:
    def __init__(self, payload):
        self.b, self.p = payload, 0

    def take(self, fmt):
        values = struct.unpack_from("<" + fmt, self.b, self.p)
        self.p += struct.calcsize("<" + fmt)
        return values if len(values) > 1 else values[0]

    def string(self):
        n = self.take("I")
        s = self.b[self.p:self.p + n].decode("utf-8")
        self.p += n
        return s

    def blob(self):
        n = self.take("I")
        s = self.b[self.p:self.p + n]
        self.p += n
        return s

    def image(self):
        codec = self.take("B")
        if codec == 0:
            return None
        cv_type, rows, cols = self.take("iii")
        data = self.blob()
        info = {"codec": "png" if codec == 1 else "raw", "cv_type": cv_type, "rows": rows,
                "cols": cols, "bytes": len(data)}
        if codec == 1:
            info["png_signature_ok"] = data[:8] == b"\x89PNG\r\n\x1a\n"
        else:
            fmt = "<%dh" % (len(data) // 2) if cv_type == 3 else "<%dB" % len(data)
            info["sample_sum"] = sum(struct.unpack(fmt, data))
        return info


def decode(rtype, payload):
    f = Fields(payload)
    if rtype == 1:
        r = {"type": "frame", "stamp_ns": f.take("q"), "sequence": f.take("q"),
             "pose": list(f.take("ddd"))}
        r["covariance"] = list(f.take("9d")) if f.take("B") else None
        r["decision_code"] = f.take("i")
        r["decision_name"] = f.string()
        r["decision_reason"] = f.string()
        r["sonar_mm"] = list(f.take("iii"))
        r["cliff_flags"] = f.take("I")
        r["disparity"] = f.image()
        r["left"] = f.image()
        return r
    if rtype == 2:
        keys = ("host_stamp_ns", "board_time_ms", "board", "left_ticks", "right_ticks")
        return dict(zip(keys, f.take("qIBii")), type="odometry")
    if rtype == 3:
        r = {"type": "status", "host_stamp_ns": f.take("q"), "board_time_ms": f.take("I"),
             "board": f.take("B"), "sonar_mm": list(f.take("iii")), "cliff_flags": f.take("I"),
             "heading_rad": f.take("d"), "motor_pwm": list(f.take("ii")), "state": f.take("i"),
             "flags": f.take("I")}
        r["raw_payload"] = f.blob().hex()
        return r
    if rtype == 4:
        return {"type": "event", "stamp_ns": f.take("q"), "code": f.take("i"),
                "name": f.string(), "text": f.string()}
    if rtype == 0x7FFF:
        keys = ("frames_written", "records_written", "frames_dropped", "records_dropped")
        return dict(zip(keys, f.take("qqqq")), type="end")
    return {"type": "unknown", "code": rtype}


def main(run_dir):
    with open(os.path.join(run_dir, "manifest.json"), encoding="utf-8") as m:
        manifest = json.load(m)
    if manifest.get("format") != "svnav-runlog":
        raise ValueError("not a svnav run manifest")
    with open(os.path.join(run_dir, manifest["records_file"]), "rb") as r:
        data = r.read()
    report = {"format_version": manifest["format_version"], "has_rig": bool(manifest["rig_yaml"]),
              "records": [], "corrupt": [], "tail": None, "closed_cleanly": False}
    for _offset, rtype, payload in parse(data, report):
        record = decode(rtype, payload)
        if record["type"] == "end":
            report["closed_cleanly"] = True
        else:
            report["records"].append(record)
    json.dump(report, sys.stdout)
    print()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
