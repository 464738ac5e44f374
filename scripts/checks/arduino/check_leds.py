"""Check what a lamp sketch pushed (the host harness's log) against leds/patterns.json.

Usage: check_leds.py PATTERNS.json LOG [--cap-ma MA]

The log has "begin N PIN TYPE", then one "show MS R,G,B ..." per strip.show() and one
"delay MS" per delay(). Checked: N and PIN are the plan's; setup() shows the panel dark once;
then the k-th lit frame is lighting k mod L's "leds", byte for byte, each followed by a wait of
the plan's cycle; every frame's estimated draw (the plan's mA per channel at 255 and idle mA
per LED) is at most the cap. With --cap-ma (a sketch whose MAX_CURRENT_MA was edited) the
frames are checked against that cap and against the plan's design colours balanced and dimmed by
the brightness that cap gives (docs/leds.md's formulas, computed here once more) instead of
patterns.json's bytes. Plain Python, no packages.
"""

import json
import sys


def fail(msg):
    print(f"check_leds: {msg}")
    sys.exit(1)


def main(argv):
    if len(argv) not in (3, 5):
        fail("usage: check_leds.py PATTERNS.json LOG [--cap-ma MA]")
    plan = json.load(open(argv[1]))
    lines = open(argv[2]).read().splitlines()
    cap = plan["max_current_ma"]
    exact = True
    if len(argv) == 5:
        if argv[3] != "--cap-ma":
            fail(f"unknown option {argv[3]}")
        cap, exact = int(argv[4]), False
    n, lightings = plan["leds"], plan["lightings"]
    if not lines or not lines[0].startswith("begin "):
        fail("the sketch never called begin()")
    _, leds, pin, _ = lines[0].split()
    if int(leds) != n or int(pin) != plan["data_pin"]:
        fail(f"begin({leds}, pin {pin}) but the plan has {n} LEDs on pin {plan['data_pin']}")
    frames, waits = [], []
    for line in lines[1:]:
        kind, *rest = line.split()
        if kind == "show":
            frames.append([tuple(int(c) for c in p.split(",")) for p in rest[1:]])
        elif kind == "delay":
            waits.append((len(frames), int(rest[0])))
        else:
            fail(f"unknown log line {line[:40]!r}")
    if not frames or any(c != (0, 0, 0) for c in frames[0]):
        fail("setup() does not show the panel dark first")
    lit = frames[1:]
    if len(lit) < 2 * len(lightings):
        fail(f"{len(lit)} lit frames: fewer than two cycles of {len(lightings)} lightings")
    per, idle = plan["ma_per_channel"], plan["idle_ma_per_led"]
    wb = plan["white_balance"]
    worst = 0.0
    balanced = [
        [tuple((c[ch] * wb[ch] + 127) // 255 for ch in range(3)) for c in l["design"]]
        for l in lightings
    ]
    if exact:
        expected = [[tuple(c) for c in l["leds"]] for l in lightings]
    else:
        most = max(sum(sum(c) for c in b) for b in balanced)
        b = 0 if cap <= n * idle else 255 if most == 0 else min(255, (cap - n * idle) * 255 * 255 // (per * most))
        expected = [[tuple(v * b // 255 for v in c) for c in bl] for bl in balanced]
    for k, frame in enumerate(lit):
        lighting = lightings[k % len(lightings)]
        if len(frame) != n:
            fail(f"frame {k} has {len(frame)} LEDs, not {n}")
        want = expected[k % len(lightings)]
        if frame != want:
            i = next(i for i in range(n) if frame[i] != want[i])
            fail(f"frame {k} ({lighting['name']}): LED {i} is {frame[i]}, expected {want[i]}")
        ma = sum(sum(c) for c in frame) * per / 255 + n * idle
        worst = max(worst, ma)
        if ma > cap:
            fail(f"frame {k} ({lighting['name']}) draws an estimated {ma:.1f} mA > cap {cap} mA")
        # The wait after this frame (frame index k + 1 counting the dark one).
        after = [ms for at, ms in waits if at == k + 2]
        if after != [plan["cycle_ms"]]:
            fail(f"frame {k}: waits {after} ms, not the plan's {plan['cycle_ms']} ms")
    print(
        f"check_leds: {len(lit)} frames of {len(lightings)} lighting(s) on {n} LEDs as planned; "
        f"worst {worst:.1f} mA <= cap {cap} mA"
    )


if __name__ == "__main__":
    main(sys.argv)
