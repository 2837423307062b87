#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Judges what the QEMU guest brought back (tests/vm/run.sh), one case at a time.

  check_results.py case OUT SUITE CASE      one gtest case of conformance.xml
  check_results.py broken OUT               the zero-debounce run must have failed
  check_results.py daemon OUT NAME PRESSES  a wood3dd session of the guest
  check_results.py --summary RESULTS        every case, for a person

OUT is run.sh's output directory (OUT/status says whether the guest ran;
OUT/results holds what it wrote). Exit 0 pass, 1 fail, 77 skipped (the
reason printed first: no kernel packages here, or the case skipped itself).
"""
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

SKIP = 77
HERE = os.path.dirname(os.path.abspath(__file__))


def guest_ran(out):
    status_file = os.path.join(out, "status")
    if not os.path.exists(status_file):
        print("FAILED: %s missing: the guest (test vm.guest) did not run or did not finish" % status_file)
        sys.exit(1)
    status = open(status_file).read().strip()
    if status.startswith("SKIPPED"):
        print(status)
        sys.exit(SKIP)
    if not status.startswith("RAN"):
        print(status)
        sys.exit(1)
    return os.path.join(out, "results")


def cases(xml_path):
    """{(suite, case): (result, [failure messages], skip message)}"""
    found = {}
    for suite in ET.parse(xml_path).getroot().iter("testsuite"):
        for tc in suite.iter("testcase"):
            failures = [f.get("message", "") for f in tc.iter("failure")]
            skipped = [s.get("message", "") for s in tc.iter("skipped")]
            result = "failed" if failures else ("skipped" if tc.get("result") == "skipped" or skipped else "passed")
            found[(suite.get("name"), tc.get("name"))] = (result, failures, skipped[0] if skipped else "",
                                                          tc.get("time"))
    return found


def check_case(out, suite, case):
    results = guest_ran(out)
    xml_path = os.path.join(results, "conformance.xml")
    if not os.path.exists(xml_path):
        print("FAILED: the guest wrote no conformance.xml; its log:")
        log = os.path.join(results, "logs", "conformance.txt")
        print(open(log).read()[-3000:] if os.path.exists(log) else "(none)")
        return 1
    found = cases(xml_path)
    if (suite, case) not in found:
        print("FAILED: %s.%s is not in the guest's conformance.xml (crashed or timed out?); the log's end:" % (suite, case))
        log = os.path.join(results, "logs", "conformance.txt")
        print(open(log).read()[-3000:] if os.path.exists(log) else "(none)")
        return 1
    result, failures, skip_message, seconds = found[(suite, case)]
    print("%s.%s in the guest: %s (%s s)" % (suite, case, result, seconds))
    for f in failures:
        print(f)
    if result == "skipped":
        print("SKIPPED in the guest: " + skip_message)
        return SKIP
    return 0 if result == "passed" else 1


def check_broken(out):
    results = guest_ran(out)
    xml_path = os.path.join(results, "broken_debounce.xml")
    if not os.path.exists(xml_path):
        print("FAILED: the guest wrote no broken_debounce.xml")
        return 1
    found = cases(xml_path)
    failed = [k for k, v in found.items() if v[0] == "failed"]
    print("zero debounce window on gpio-sim: %d case(s), %d failed" % (len(found), len(failed)))
    for k in failed:
        for f in found[k][1]:
            print(f)
    return 0 if found and failed else 1


def check_daemon(out, name, presses):
    results = guest_ran(out)
    d = os.path.join(results, "daemon-" + name)
    verdict_file = os.path.join(d, "verdict.json")
    log = os.path.join(results, "logs", "daemon-%s.txt" % name)
    if not os.path.exists(verdict_file):
        print("FAILED: no %s; the guest's log:" % verdict_file)
        print(open(log).read()[-4000:] if os.path.exists(log) else "(none)")
        return 1
    v = json.load(open(verdict_file))
    print(json.dumps(v))
    problems = []
    if v.get("daemon_rc") != 0:
        problems.append("wood3dd exited %s" % v.get("daemon_rc"))
    sessions = os.path.join(d, "data", "sessions")
    ids = sorted(os.listdir(sessions)) if os.path.isdir(sessions) else []
    if len(ids) != 1:
        problems.append("expected one session, found %s" % ids)
    else:
        session = os.path.join(sessions, ids[0])
        p = subprocess.run([sys.executable, os.path.join(HERE, "..", "daemon", "check_session.py"), session,
                            "--finished"], capture_output=True, text=True)
        if p.returncode != 0:
            problems.append("check_session.py: " + p.stderr.strip())
        else:
            checked = json.loads(p.stdout)
            stored = checked.get("sections", [])
            if len(stored) != presses or checked.get("missing"):
                problems.append("%d stored sections and %s missing, expected %d stored" %
                                (len(stored), checked.get("missing"), presses))
            for sidecar in sorted(os.listdir(os.path.join(session, "sections"))):
                if sidecar.endswith(".json"):
                    meta = json.load(open(os.path.join(session, "sections", sidecar)))
                    if "applied" not in json.dumps(meta):
                        problems.append(sidecar + ": no applied settings in the sidecar")
    pulses = v.get("pulses_ms", [])
    if len(pulses) != presses:
        problems.append("%d pulses seen on the microtome line, expected %d" % (len(pulses), presses))
    # The width itself is the conformance suite's business (19-25 ms there);
    # here the daemon and the watcher run beside libcamera's or vivid's
    # threads on two emulated CPUs, and single pulses were seen from 8 to
    # 67 ms (the watcher or the daemon descheduled, TCG): the bound only
    # says each is a step pulse, seen, and not a held line.
    for w in pulses:
        if not 1.0 <= w <= 150.0:
            problems.append("a pulse of %.1f ms on the microtome line (step_pulse_ms = 20)" % w)
    for p in problems:
        print("FAILED: " + p)
    if problems and os.path.exists(log):
        print(open(log).read()[-4000:])
    return 1 if problems else 0


def summary(results):
    xml_path = os.path.join(results, "conformance.xml")
    if not os.path.exists(xml_path):
        print("no conformance.xml in %s" % results)
        return 1
    bad = 0
    for (suite, case), (result, failures, skip, seconds) in sorted(cases(xml_path).items()):
        print("  %-8s %s.%s (%s s)%s" % (result, suite, case, seconds, (": " + skip) if skip else ""))
        for f in failures:
            print("           " + f.replace("\n", "\n           "))
        bad += result == "failed"
    return 1 if bad else 0


def main(argv):
    if len(argv) >= 2 and argv[0] == "--summary":
        return summary(argv[1])
    if len(argv) == 4 and argv[0] == "case":
        return check_case(argv[1], argv[2], argv[3])
    if len(argv) == 2 and argv[0] == "broken":
        return check_broken(argv[1])
    if len(argv) == 4 and argv[0] == "daemon":
        return check_daemon(argv[1], argv[2], int(argv[3]))
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
