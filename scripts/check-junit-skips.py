#!/usr/bin/python3
"""Lists the tests a run skipped, from its JUnit file: `ctest --output-junit FILE` (exit 77
under SKIP_RETURN_CODE, or a missing requirement) or `pytest --junitxml FILE`.

Usage: check-junit-skips.py JUNIT.xml [--fail]
Prints one line per test not run ("SKIPPED <name>: <reason>") and a summary; with --fail,
exits 1 when there is any (CI: every test is expected to run there)."""
import sys
import xml.etree.ElementTree as ET


def main():
    args = [a for a in sys.argv[1:] if a != "--fail"]
    if len(args) != 1:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    try:
        root = ET.parse(args[0]).getroot()
    except (OSError, ET.ParseError) as e:
        print("check-junit-skips: cannot read %s: %s" % (args[0], e), file=sys.stderr)
        return 2
    cases = root.iter("testcase")
    total, skipped = 0, []
    for case in cases:
        total += 1
        status = case.get("status", "")
        skip = case.find("skipped")
        if status in ("notrun", "disabled") or skip is not None:
            why = skip.get("message", "") if skip is not None else status
            # The test's own reason: its "SKIPPED: <reason>" line (tests/test_support.hpp).
            out = case.findtext("system-out") or ""
            reasons = [line[len("SKIPPED: "):] for line in out.splitlines() if line.startswith("SKIPPED: ")]
            name = case.get("name", "?")
            if case.get("classname") not in (None, "", name):  # pytest: module.function
                name = case.get("classname") + "::" + name
            skipped.append((name, reasons[0] if reasons else why))
    for name, why in skipped:
        print("SKIPPED %s: %s" % (name, why))
    print("%s: %d of %d tests not run (skipped)" % (args[0], len(skipped), total))
    return 1 if skipped and "--fail" in sys.argv[1:] else 0


if __name__ == "__main__":
    sys.exit(main())
