#!/usr/bin/env python3
"""The README keeps its promises (issue 24): every command block in it runs, the examples it shows are
the files in examples/ and print what it says, and its `tripod demo` figures are what the demo prints.

Each fenced block of the README is preceded by a marker comment, and a block without one fails:
  <!-- readme: run -->                    a shell block, run here (bash, set -e) in a fresh folder
  <!-- readme: skip (REASON) -->          not run, for the reason given (it must give one)
  <!-- readme: FILE -->                   the block is FILE's text, exactly
  <!-- readme: output of PROGRAM -->      PROGRAM (in the build's bin/) prints exactly the block
  <!-- readme: cmake, test/install -->    a consumer's CMake lines that test/install/CMakeLists.txt has
In a block that runs, `tripod` is the build's tool; what differs from a person's terminal is only what
keeps the run to itself beside other tests: the DCU's port is a free one, the station listens on a free
port with its runtime folder in the test's folder, and each command put in the background is waited for
until it is ready. Background commands are killed when the block ends. The machine's blocks run at the
robot file's watchdog (0.1 s), so ctest runs this test alone (RUN_SERIAL), as it runs the station's.

usage: readme_test.py SOURCE_DIR BIN_DIR [PYTHONPATH]
"""
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile

src, bindir = sys.argv[1], sys.argv[2]
pypath = sys.argv[3] if len(sys.argv) > 3 else ""
readme = open(os.path.join(src, "README.md"), encoding="utf-8").read()
failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL:", msg, flush=True)


# the blocks and their markers
blocks = []  # (marker or None, lang, text, line)
lines = readme.split("\n")
i = 0
while i < len(lines):
    m = re.match(r"^```(\w*)\s*$", lines[i])
    if m:
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        marker = None
        k = i - 1
        while k >= 0 and lines[k].strip() == "":
            k -= 1
        mm = re.match(r"^<!-- readme: (.*) -->$", lines[k].strip()) if k >= 0 else None
        if mm:
            marker = mm.group(1)
        blocks.append((marker, m.group(1), "\n".join(lines[i + 1:j]) + "\n", i + 1))
        i = j + 1
    else:
        i += 1

print(f"readme_test: {len(blocks)} blocks in README.md")


def free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def shell_for(block, work):
    """The block as a script: the DCU's port free, background commands waited for, killed at the end."""
    port = free_port()
    out = ["set -euo pipefail",
           "trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true' EXIT",
           "wait_for() { for _ in $(seq 1 300); do [ -e \"$1\" ] && return 0; sleep 0.1; done; "
           "echo \"readme_test: $1 never appeared\" >&2; return 1; }"]
    n = 0
    for line in block.split("\n"):
        cmd = line.split("#", 1)[0].rstrip() if not line.lstrip().startswith("#") else ""
        if not cmd:
            continue
        cmd = cmd.replace("udp://127.0.0.1:5555", f"udp://127.0.0.1:{port}")
        background = cmd.endswith("&")
        if background:
            cmd = cmd[:-1].rstrip()
            n += 1
            if " dcu-sim " in f" {cmd} ":
                ready = f"{work}/ready{n}"
                out.append(f"{cmd} --ready {ready} > {work}/bg{n}.log 2>&1 &")
                out.append(f"wait_for {ready}")
            elif " station " in f" {cmd} ":
                out.append(f"{cmd} --listen http://127.0.0.1:0 > {work}/bg{n}.log 2>&1 &")
                out.append(f"wait_for {work}/xdg/tripod/station.json")
            else:
                out.append(f"{cmd} > {work}/bg{n}.log 2>&1 &")
                out.append("sleep 1")
        else:
            out.append(f"echo '$ {cmd}'")
            out.append(cmd)
    return "\n".join(out) + "\n"


def run_block(text, where):
    """Runs a shell block in a fresh folder; None, or why it failed."""
    with tempfile.TemporaryDirectory(prefix="readme-") as work:
        os.mkdir(f"{work}/xdg", 0o700)
        e = dict(env, XDG_RUNTIME_DIR=f"{work}/xdg")
        # its own process group, so that whatever it left running is stopped with it, even on a time-out
        p = subprocess.Popen(["bash", "-c", shell_for(text, work)], cwd=work, env=e, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, start_new_session=True)
        try:
            out, err = p.communicate(timeout=240)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
            return "the block did not end within 240 s"
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        print(out, end="")
        if p.returncode == 0:
            return None
        logs = "".join(open(os.path.join(work, f)).read() for f in sorted(os.listdir(work)) if f.startswith("bg"))
        return f"exit {p.returncode}: {out.strip()[-800:]} {err.strip()[-1500:]} {logs[-1500:]}"


env = dict(os.environ)
env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
if pypath:
    env["PYTHONPATH"] = pypath
ran = skipped = 0
cpp_out = None
py_out = None
for marker, lang, text, line in blocks:
    where = f"README.md:{line}"
    if marker is None:
        fail(f"{where}: a ```{lang} block with no <!-- readme: ... --> marker")
        continue
    if marker == "run":
        # a block that drives the machine in real time may meet a hiccup of a loaded machine (the DCU's
        # watchdog is 0.1 s): it is run once more, and fails only if it fails twice
        errors = []
        for attempt in (1, 2):
            err = run_block(text, where)
            if err is None:
                break
            errors.append(err)
            print(f"readme_test: {where}: attempt {attempt} failed: {err}", flush=True)
        if len(errors) == 2:
            fail(f"{where}: failed twice: {errors[-1]}")
        ran += 1
    elif marker.startswith("skip"):
        if not re.match(r"^skip \(.{10,}\)$", marker):
            fail(f"{where}: a skipped block must say why: {marker}")
        skipped += 1
    elif marker.startswith("output of "):
        prog = marker[len("output of "):]
        r = subprocess.run([os.path.join(bindir, prog)], capture_output=True, text=True, timeout=60)
        if r.returncode != 0 or r.stdout != text:
            fail(f"{where}: {prog} printed {r.stdout!r} (exit {r.returncode}), the README shows {text!r}")
        cpp_out = r.stdout
    elif marker.startswith("cmake"):
        consumer = open(os.path.join(src, "test/install/CMakeLists.txt")).read()
        for l in text.split("\n"):
            code = l.split("#", 1)[0].strip()
            head = code.split("(")[0]
            if code and head == "find_package" and code not in consumer:
                fail(f"{where}: the consumer test (test/install) does not use `{code}`")
    else:
        path = os.path.join(src, marker)
        if not os.path.isfile(path):
            fail(f"{where}: {marker}: no such file")
            continue
        if open(path).read() != text:
            fail(f"{where}: the block is not {marker}'s text")
        if marker.endswith(".py"):
            if not pypath:
                print(f"readme_test: {marker} not run (built without the Python module)")
                continue
            r = subprocess.run([sys.executable, path], capture_output=True, text=True, timeout=120, env=env, cwd=src)
            print(r.stdout, end="")
            if r.returncode != 0:
                fail(f"{where}: {marker} exited {r.returncode}: {r.stderr.strip()[-1500:]}")
            py_out = r.stdout

# the Python and the C++ example print the same initial reading and the same duration
if cpp_out is not None and py_out is not None:
    for key in ("M0 = ", "T = "):
        c = [l for l in cpp_out.split("\n") if l.startswith(key)]
        p = [l for l in py_out.split("\n") if l.startswith(key)]
        if not c or not p or c[0].split(",")[0] != p[0].split(",")[0] and key == "T = ":
            fail(f"the examples disagree on '{key}': C++ {c} Python {p}")
        if key == "M0 = " and (not c or not p or c[0] != p[0]):
            fail(f"the examples disagree on M0: C++ {c} Python {p}")

# the figures table's `tripod demo` rows against what the demo prints
with tempfile.TemporaryDirectory(prefix="readme-demo-") as work:
    r = subprocess.run([os.path.join(bindir, "tripod"), "demo", "--out", work], capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        fail(f"tripod demo exited {r.returncode}: {r.stderr.strip()}")
    demo = r.stdout
rows = [l for l in lines if l.startswith("|") and l.rstrip().endswith("| `tripod demo` |")]
if len(rows) < 3:
    fail(f"the figures table has {len(rows)} `tripod demo` rows; expected its headline figures")
checked = 0
for row in rows:
    cells = [c.strip() for c in row.strip().strip("|").split("|")]
    for num in re.findall(r"-?\d+\.\d+", cells[1]):
        checked += 1
        if num not in demo:
            fail(f"README figure {num} ({cells[0]}) is not in what `tripod demo` prints")

print(f"readme_test: ran {ran} blocks, skipped {skipped} (each with its reason), "
      f"checked {checked} demo figures in {len(rows)} rows")
if failures:
    print(f"readme_test: {len(failures)} failure(s)")
    sys.exit(1)
print("readme_test: ok")
