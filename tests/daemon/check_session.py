#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Checks a wood3dd session directory independently of wood3d's own code.

Every manifest line's CRC; every index from 0 to the last accounted for
exactly once (a stored section or a missing one, with a reason); every
stored PNG and sidecar against the manifest's size and CRC-32, the PNG
decoded with zlib to its full size; the sidecar's settings as requested.
A torn last line (no newline) is allowed unless --finished is given.

Prints one JSON object: {"sections": [...], "missing": [...], "finished": bool}.
Exit 1 with the reasons on stderr when anything does not hold.
"""
import argparse
import json
import os
import struct
import sys
import zlib


def crc_hex(b):
    return "%08x" % (zlib.crc32(b) & 0xFFFFFFFF)


def png_pixels_ok(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return "not a PNG signature"
    at, idat, width, height, colour = 8, b"", 0, 0, 0
    while at < len(data):
        (n,) = struct.unpack(">I", data[at:at + 4])
        kind = data[at + 4:at + 8]
        body = data[at + 8:at + 8 + n]
        (crc,) = struct.unpack(">I", data[at + 8 + n:at + 12 + n])
        if zlib.crc32(kind + body) & 0xFFFFFFFF != crc:
            return "chunk %s: CRC mismatch" % kind
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
        at += 12 + n
    channels = {0: 1, 2: 3}.get(colour)
    if channels is None:
        return "unexpected colour type %d" % colour
    raw = zlib.decompress(idat)
    if len(raw) != (width * channels + 1) * height:
        return "pixel data %d bytes, expected %d" % (len(raw), (width * channels + 1) * height)
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("session")
    ap.add_argument("--finished", action="store_true", help="the session must be finished")
    args = ap.parse_args()
    problems = []
    text = open(os.path.join(args.session, "manifest.jsonl"), "rb").read()
    lines = text.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    elif lines:
        if args.finished:
            problems.append("torn last line in a finished session")
        lines.pop()  # torn by a kill mid-append: allowed
    final = {}
    cuts = {}
    finished = False
    for n, raw in enumerate(lines, 1):
        try:
            obj = json.loads(raw)
        except ValueError:
            problems.append("line %d: not JSON" % n)
            continue
        crc = obj.pop("crc", None)
        body = json.dumps(obj, separators=(",", ":"), ensure_ascii=False).encode()
        if crc != crc_hex(body):
            problems.append("line %d: CRC %s does not match" % (n, crc))
        kind = obj.get("kind")
        if kind == "finished":
            finished = True
        if kind == "cut":
            cuts[obj["index"]] = cuts.get(obj["index"], 0) + 1
        if kind in ("section", "missing"):
            i = obj["index"]
            # A section found damaged at a resume is listed missing after it.
            relisted = kind == "missing" and obj.get("damaged") is True and final.get(i, {}).get("kind") == "section"
            if i in final and not relisted:
                problems.append("index %d recorded twice (%s, %s)" % (i, final[i]["kind"], kind))
            final[i] = obj
    for i, c in cuts.items():
        if c != 1:
            problems.append("index %d cut %d times" % (i, c))
    top = max(list(cuts) + list(final) + [-1])
    for i in range(top + 1):
        if i not in final and (args.finished or i != top):
            problems.append("index %d: neither stored nor recorded missing" % i)
        if i not in cuts:
            problems.append("index %d: no cut line" % i)
    sections, missing = [], []
    for i, obj in sorted(final.items()):
        if obj["kind"] == "missing":
            if not obj.get("reason"):
                problems.append("missing index %d has no reason" % i)
            missing.append({"index": i, "reason": obj.get("reason")})
            continue
        png = os.path.join(args.session, obj["png"])
        side = os.path.join(args.session, obj["json"])
        try:
            pb = open(png, "rb").read()
            sb = open(side, "rb").read()
        except OSError as e:
            problems.append("index %d: %s" % (i, e))
            continue
        if len(pb) != obj["png_bytes"] or crc_hex(pb) != obj["png_crc32"]:
            problems.append("%s: size or CRC differs from the manifest" % png)
        if crc_hex(sb) != obj["json_crc32"]:
            problems.append("%s: CRC differs from the manifest" % side)
        why = png_pixels_ok(png)
        if why:
            problems.append("%s: %s" % (png, why))
        meta = json.loads(sb)
        req, got = meta.get("requested_settings", {}), meta.get("applied_settings", {})
        # A real device may lack a control (declared not applied) or hold the
        # step nearest the request (declared on_control_step, one step off
        # at most: 0.5 percentage points, or 1 % of a factor).
        excused = set(meta.get("not_applied_by_device", []))
        stepped = set(meta.get("on_control_step", []))
        for key in sorted(set(req) | set(got)):
            if req.get(key) == got.get(key) or key in excused:
                continue
            a, b = got.get(key), req.get(key)
            near = isinstance(a, (int, float)) and isinstance(b, (int, float)) and (
                abs(a - b) <= 0.5 if key.endswith("_percent") else abs(a - b) <= 0.01 * max(abs(b), 1e-9))
            if key in stepped and near:
                continue
            problems.append("%s: applied %s = %s, requested %s" % (side, key, a, b))
        if meta.get("requested_settings", {}).get("exposure_us") != 248640:
            problems.append("%s: exposure is not the fixed 248640 us" % side)
        sections.append(i)
    if args.finished and not finished:
        problems.append("the session is not finished")
    for p in problems:
        print("check_session: " + p, file=sys.stderr)
    print(json.dumps({"sections": sections, "missing": missing, "finished": finished}))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
