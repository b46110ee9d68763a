"""The pbgi command line, run as a user runs it: exit codes (README: 0 on success, --help and
--version; 2 for bad input, usage errors included; 3 for an internal error), the message on
stderr, and a render that `pbgi compare` reads back. Standard library only.
Usage: test_cli.py --pbgi PBGI --source REPO --version X.Y.Z TEST"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

EXR_MAGIC = b"\x76\x2f\x31\x01"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
ARGS = None


def check(cond, what):
    if not cond:
        raise AssertionError(what)


def pbgi(*args, cwd=None):
    return subprocess.run([ARGS.pbgi] + list(args), capture_output=True, text=True, timeout=100,
                          cwd=cwd)


def expect_exit(code, args, cwd=None):
    r = pbgi(*args, cwd=cwd)
    print("pbgi %s -> %d %s" % (" ".join(args), r.returncode, r.stderr.strip()[:160]), flush=True)
    check(r.returncode == code, "pbgi %s exited %d, expected %d; stderr: %s"
          % (" ".join(args), r.returncode, code, r.stderr))
    return r


def test_version(tmp):
    """--version prints the version and exits 0 (CLI11 exited 106, a subcommand being required);
    --help and a subcommand's --help exit 0 and list what they should."""
    r = expect_exit(0, ["--version"])
    check(r.stdout.strip() == ARGS.version, "--version printed %r" % r.stdout)
    r = expect_exit(0, ["--help"])
    for word in ("render", "compare", "submit"):
        check(word in r.stdout, "--help lacks %s: %s" % (word, r.stdout))
    r = expect_exit(0, ["render", "--help"])
    check("--output" in r.stdout and "--threads" in r.stdout, "render --help: %s" % r.stdout)


def test_usage_errors(tmp):
    """Every kind of CLI11 parse error exits 2 (CLI11's own codes were 104 to 109), with a message
    on stderr and nothing on stdout."""
    scene = os.path.join(ARGS.source, "examples", "cornell.gltf")
    out = os.path.join(tmp, "x.exr")
    cases = [
        [],                                                      # no subcommand (106)
        ["frobnicate"],                                          # unknown subcommand (109)
        ["--bogus"],                                             # unknown option (109)
        ["render"],                                              # missing positional (106)
        ["render", scene],                                       # missing -o (106)
        ["render", scene, "-o", out, "--width", "0"],            # out of range (105)
        ["render", scene, "-o", out, "--width", "wide"],         # not a number (105)
        ["render", scene, "-o", out, "--spp"],                   # option without value (114)
        ["render", scene, scene, "-o", out],                     # extra positional (109)
        ["render", scene, "-o", out, "--threads", "-1"],         # out of range (105)
        ["compare", out],                                        # missing reference (106)
    ]
    for args in cases:
        r = expect_exit(2, args)
        check(r.stderr.strip(), "pbgi %s: no message on stderr" % " ".join(args))
        check(not r.stdout.strip(), "pbgi %s wrote to stdout: %s" % (" ".join(args), r.stdout))
        check(not os.path.exists(out), "a usage error wrote %s" % out)


def test_bad_input(tmp):
    """Input that parses but is wrong exits 2 with one 'pbgi: ' line and writes no output."""
    scene = os.path.join(ARGS.source, "examples", "cornell.gltf")
    out = os.path.join(tmp, "x.exr")
    not_exr = os.path.join(tmp, "not.exr")
    with open(not_exr, "wb") as f:
        f.write(b"not an EXR")
    cases = [
        ["render", os.path.join(tmp, "missing.gltf"), "-o", out],
        ["render", scene, "-o", os.path.join(tmp, "x.tiff")],
        ["render", scene, "-o", out, "--set", "no_such_setting=1"],
        ["render", scene, "-o", out, "--set", "spp"],
        ["compare", not_exr, not_exr],
        ["compare", os.path.join(tmp, "missing.exr"), not_exr],
    ]
    for args in cases:
        r = expect_exit(2, args)
        lines = r.stderr.strip().splitlines()
        check(len(lines) == 1 and lines[0].startswith("pbgi: "),
              "pbgi %s: stderr is not one 'pbgi:' line: %r" % (" ".join(args), r.stderr))
        check(not os.path.exists(out), "bad input wrote %s" % out)
    check(sorted(os.listdir(tmp)) == ["not.exr"], "files left behind: %s" % os.listdir(tmp))


def test_render_compare(tmp):
    """A small render to EXR (with AOVs) and PNG; `pbgi compare` reads the EXR back: zero error
    against itself, exit 1 above --threshold against a different render, 0 below it."""
    scene = os.path.join(ARGS.source, "examples", "cornell.gltf")
    small = ["--width", "16", "--height", "12", "--threads", "1", "--set", "preset=draft",
             "--set", "surfel_count=2000"]
    a, b, png = (os.path.join(tmp, n) for n in ("a.exr", "b.exr", "a.png"))
    expect_exit(0, ["render", scene, "-o", a] + small)
    expect_exit(0, ["render", scene, "-o", b, "--spp", "1"] + small)
    expect_exit(0, ["render", scene, "-o", png] + small)
    with open(a, "rb") as f:
        data = f.read()
    check(data.startswith(EXR_MAGIC), "not an EXR")
    for channel in (b"direct.R", b"indirect.G", b"albedo.B", b"normal.X", b"depth.Z"):
        check(channel in data[:4096], "EXR lacks %s" % channel.decode())
    with open(png, "rb") as f:
        check(f.read(8) == PNG_MAGIC, "not a PNG")
    same = json.loads(expect_exit(0, ["compare", a, a, "--json"]).stdout)
    check(same["rmse"] == 0 and same["rel_mse"] == 0, "a against itself: %s" % same)
    other = json.loads(expect_exit(0, ["compare", b, a, "--json"]).stdout)
    check(other["rel_mse"] > 0, "1 spp equals the default: %s" % other)
    expect_exit(1, ["compare", b, a, "--threshold", "%.17g" % (other["rel_mse"] * 0.5)])
    expect_exit(0, ["compare", b, a, "--threshold", "%.17g" % (other["rel_mse"] * 2.0)])


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgi", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--version", required=True)
    ap.add_argument("test")
    ARGS = ap.parse_args()
    test = globals().get("test_" + ARGS.test)
    if not test:
        sys.exit("unknown test %s" % ARGS.test)
    with tempfile.TemporaryDirectory(prefix="pbgi_cli_") as tmp:
        test(tmp)
    print("PASS", ARGS.test)


if __name__ == "__main__":
    main()
