"""The pbgi command line, run as a user runs it: exit codes (docs/cli.md: 0 on success, --help and
--version; 2 for bad input, usage errors included; 3 for an internal error), the message on
stderr, and a render that `pbgi compare` reads back. Standard library only.
Usage: test_cli.py --pbgi PBGI --source REPO --version X.Y.Z TEST"""
import argparse
import hashlib
import json
import os
import re
import struct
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


def exr_header(data):
    """{name: (type, value bytes)} of a single-part EXR's header."""
    check(data.startswith(EXR_MAGIC), "not an EXR")
    at, attrs = 8, {}
    while data[at] != 0:
        name_end = data.index(b"\0", at)
        type_end = data.index(b"\0", name_end + 1)
        size = struct.unpack_from("<i", data, type_end + 1)[0]
        attrs[data[at:name_end].decode()] = (data[name_end + 1:type_end].decode(),
                                             data[type_end + 5:type_end + 5 + size])
        at = type_end + 5 + size
    return attrs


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
    # The header: what pbrt-v4 and Blender write, and the CLI's own strings.
    attrs = exr_header(data)
    settings = json.loads(attrs["pbgi.settings"][1].decode())
    check(settings["preset"] == "draft" and settings["surfel_count"] == 2000,
          "settings %s" % settings)
    with open(scene, "rb") as f:
        scene_id = hashlib.sha256(f.read()).hexdigest()
    check(attrs["pbgi.sceneId"] == ("string", scene_id.encode()),
          "scene id %r" % (attrs.get("pbgi.sceneId"),))
    check(attrs["software"] == ("string", ("pbgi " + ARGS.version).encode()), "software")
    check(attrs["samplesPerPixel"] == ("int", struct.pack("<i", settings["spp"])), "spp")
    for name in ("worldToCamera", "worldToNDC"):
        check(attrs[name][0] == "m44f" and len(attrs[name][1]) == 64,
              "%s: %r" % (name, attrs.get(name)))
    check(attrs["renderTimeSeconds"][0] == "float", "renderTimeSeconds")
    for channel in (b"A\0", b"emission.R\0"):
        check(channel in attrs["channels"][1], "EXR lacks %s" % channel)
    same = json.loads(expect_exit(0, ["compare", a, a, "--json"]).stdout)
    check(same["rmse"] == 0 and same["rel_mse"] == 0, "a against itself: %s" % same)
    other = json.loads(expect_exit(0, ["compare", b, a, "--json"]).stdout)
    check(other["rel_mse"] > 0, "1 spp equals the default: %s" % other)
    expect_exit(1, ["compare", b, a, "--threshold", "%.17g" % (other["rel_mse"] * 0.5)])
    expect_exit(0, ["compare", b, a, "--threshold", "%.17g" % (other["rel_mse"] * 2.0)])
    # An sRGB PNG against a linear EXR: compared, with a warning naming the PNG; none for two
    # EXRs or two PNGs.
    for x, y in ((png, a), (a, png)):
        r = expect_exit(0, ["compare", x, y])
        check("warning: %s is sRGB-encoded" % png in r.stderr, "no sRGB warning: %r" % r.stderr)
    for x, y in ((a, b), (png, png)):
        r = expect_exit(0, ["compare", x, y])
        check("warning" not in r.stderr, "compare %s %s warned: %r" % (x, y, r.stderr))


SMALL = ["--width", "16", "--height", "12", "--threads", "1", "--set", "surfel_count=2000"]


def cornell():
    return os.path.join(ARGS.source, "examples", "cornell.gltf")


def test_output_checks(tmp):
    """The output is checked before anything is loaded, rendered or uploaded: its folder exists,
    is a folder and is writable, and its extension names a format (-o x.jpg is refused, not
    written as PNG). A missing scene with a bad output reports the output: it came first."""
    missing_scene = os.path.join(tmp, "missing.gltf")
    offline = ["--server", "http://127.0.0.1:9"]  # nothing listens: a check after it would fail
    cases = [
        (["-o", "/nonexistent/dir/a.exr"], "does not exist"),
        (["-o", os.path.join(tmp, "x.jpg")], "unknown image format"),
        (["-o", os.path.join(tmp, "x")], "unknown image format"),
        (["-o", os.path.join(tmp, "dir.exr")], "is a folder"),
        (["-o", os.path.join(tmp, "not_a_dir.png", "a.png")], "does not exist"),
        (["-o", os.path.join(tmp, "a.png"), "--stats", "/nonexistent/s.json"], "does not exist"),
    ]
    os.mkdir(os.path.join(tmp, "dir.exr"))
    with open(os.path.join(tmp, "not_a_dir.png"), "w") as f:
        f.write("a file, not a folder")
    for out, message in cases:
        for command in (["render", missing_scene], ["submit", missing_scene] + offline):
            r = expect_exit(2, command + out)
            check(message in r.stderr and out[-1] in r.stderr,
                  "pbgi %s: expected %r about %s: %r" % (command[0], message, out[-1], r.stderr))
    # submit's default output is SCENE.png in the working folder: a .jpg scene name is fine.
    r = expect_exit(2, ["submit", missing_scene] + offline, cwd=tmp)
    check("cannot open scene" in r.stderr, "submit with a good default output: %r" % r.stderr)
    check(sorted(os.listdir(tmp)) == ["dir.exr", "not_a_dir.png"], "left: %s" % os.listdir(tmp))


def test_shared_flags(tmp):
    """--preset and --method are the settings of the same name (bit-identical images), bad
    names exit 2 naming the key, and render and submit take the same rendering flags with the
    same defaults."""
    a, b, c, d = (os.path.join(tmp, n) for n in ("a.exr", "b.exr", "c.exr", "d.exr"))
    expect_exit(0, ["render", cornell(), "-o", a, "--preset", "draft"] + SMALL)
    expect_exit(0, ["render", cornell(), "-o", b, "--set", "preset=draft"] + SMALL)
    expect_exit(0, ["render", cornell(), "-o", c, "--preset", "draft", "--method", "pathtrace"]
                + SMALL)
    expect_exit(0, ["render", cornell(), "-o", d, "--set", "preset=draft", "--set",
                    "method=pathtrace"] + SMALL)
    for x, y, same in ((a, b, True), (c, d, True), (a, c, False)):
        m = json.loads(expect_exit(0, ["compare", x, y, "--json"]).stdout)
        check((m["rmse"] == 0) == same, "%s vs %s: rmse %g" % (x, y, m["rmse"]))
    for flag, key in (("--preset", "preset"), ("--method", "method")):
        for command in (["render"], ["submit", "--server", "http://127.0.0.1:9"]):
            r = expect_exit(2, command + [cornell(), "-o", os.path.join(tmp, "e.exr"), flag,
                                          "fastest"])
            check(r.stderr.startswith("pbgi: " + key + ":"),
                  "%s %s: %r" % (command, flag, r.stderr))

    def options(command):
        """{flag: default or None} from `pbgi COMMAND --help`."""
        found = {}
        for line in expect_exit(0, [command, "--help"]).stdout.splitlines():
            m = re.match(r"^\s+(?:-\w,)?(--[\w-]+)(.*)", line)
            if m:
                default = re.search(r"=(\S+)$", m.group(2))
                found[m.group(1)] = default.group(1) if default else None
        return found
    render, submit = options("render"), options("submit")
    shared = ["--output", "--width", "--height", "--camera", "--spp", "--preset", "--method",
              "--set", "--settings", "--stats", "--progress", "--quiet"]
    for flag in shared:
        check(flag in render and flag in submit, "%s missing: render %s, submit %s"
              % (flag, sorted(render), sorted(submit)))
        check(render[flag] == submit[flag], "%s defaults differ: %s vs %s"
              % (flag, render[flag], submit[flag]))
    check(render["--width"] == "512", "render --width default %s" % render["--width"])


def test_progress(tmp):
    """--progress=json: one JSON object per line, phases in order (loading, baking, gathering,
    encoding, done), fractions in [0, 1] never going back within a phase, elapsed never going
    back; --quiet: nothing on stderr; stderr a pipe: no progress, only the summary; stderr a
    terminal: a line rewritten with \\r that names the phase, elapsed and remaining time."""
    out = os.path.join(tmp, "a.exr")
    r = expect_exit(0, ["render", cornell(), "-o", out, "--progress=json"] + SMALL)
    events = [json.loads(line) for line in r.stderr.splitlines()]
    phases = []
    for e in events:
        if not phases or phases[-1] != e["phase"]:
            phases.append(e["phase"])
    check(phases == ["loading", "baking", "gathering", "encoding", "done"], "phases %s" % phases)
    last = {}
    elapsed = 0.0
    for e in events:
        check(e["elapsed_s"] >= elapsed, "elapsed went back: %s" % e)
        elapsed = e["elapsed_s"]
        if e["phase"] == "done":
            check(e["output"] == out, "done: %s" % e)
            continue
        check(0.0 <= e["fraction"] <= 1.0, "fraction out of [0, 1]: %s" % e)
        check(e["fraction"] >= last.get(e["phase"], 0.0), "fraction went back: %s" % e)
        last[e["phase"]] = e["fraction"]
        check(e["remaining_s"] is None or e["remaining_s"] >= 0.0, "remaining: %s" % e)
    check(last["gathering"] == 1.0 and last["encoding"] == 1.0, "phases did not end: %s" % last)
    r = expect_exit(0, ["render", cornell(), "-o", out, "--quiet"] + SMALL)
    check(r.stderr == "", "--quiet wrote %r" % r.stderr)
    r = expect_exit(0, ["render", cornell(), "-o", out] + SMALL)
    check(r.stderr.startswith("wrote ") and "\r" not in r.stderr and len(r.stderr.splitlines())
          == 1, "a pipe got progress: %r" % r.stderr)
    import pty
    master, slave = pty.openpty()
    p = subprocess.Popen([ARGS.pbgi, "render", cornell(), "-o", out] + SMALL, stderr=slave,
                         stdout=subprocess.DEVNULL)
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # EIO once the child has closed the terminal
            break
        if not chunk:
            break
        seen += chunk
    check(p.wait(timeout=100) == 0, "render on a terminal exited %d" % p.returncode)
    os.close(master)
    text = seen.decode()
    for word in ("\r", "gathering", "100%", "elapsed", "remaining", "wrote "):
        check(word in text, "terminal progress lacks %r: %r" % (word, text))


def external_gltf(tmp):
    """A textured room (examples/gltf_util.py) with its buffer and its PNG texture as files beside
    the .gltf (names with a space, percent-encoded in the URIs), as Blender's "glTF Separate"
    export writes them."""
    import base64
    sys.path.insert(0, os.path.join(ARGS.source, "examples"))
    import gltf_util
    d = gltf_util.Document("test_cli")
    room, block = gltf_util.Mesh(), gltf_util.Mesh()
    room.add_box((-1, 0, -1), (1, 2, 1), outward=False, uv_per_metre=2.0)
    block.add_box((-0.4, 0, -0.3), (0.2, 0.8, 0.3))
    checker = gltf_util.png_rgb(4, 4, lambda x, y: (230, 40, 40) if (x + y) % 2 else (40, 40, 230))
    d.mesh_node("room", [(room, d.material("walls", (1, 1, 1), texture_png=checker))])
    d.mesh_node("block", [(block, d.material("block", (0.7, 0.7, 0.7)))])
    d.light("point", (0.3, 1.7, 0.4), (1, 1, 1), 3.0)
    d.camera((0.0, 1.0, 0.95), (0.0, 0.8, 0.0), 70.0)
    folder = os.path.join(tmp, "separate")
    os.mkdir(folder)
    path = os.path.join(folder, "scene.gltf")
    d.write_gltf(path)
    with open(path) as f:
        doc = json.load(f)
    for kind, name in (("buffers", "geometry data.bin"), ("images", "checker tex.png")):
        item = doc[kind][0]
        with open(os.path.join(folder, name), "wb") as f:
            f.write(base64.b64decode(item["uri"].split(",", 1)[1]))
        item["uri"] = name.replace(" ", "%20")
    with open(path, "w") as f:
        json.dump(doc, f)
    return path


def test_pack_errors(tmp):
    """submit packs a .gltf's external files before it connects, refusing what the loader
    refuses (a missing file, `..`, an absolute path) with exit 2 naming the glTF path."""
    with open(os.path.join(ARGS.source, "examples", "cornell_small.gltf")) as f:
        doc = json.load(f)
    for uri, message in (("missing.bin", "cannot open"), ("../up.bin", "`..`"),
                         ("/etc/hostname", "only relative paths"), ("a%2F..%2Fb.bin", "`..`")):
        doc["buffers"][0]["uri"] = uri
        path = os.path.join(tmp, "scene.gltf")
        with open(path, "w") as f:
            json.dump(doc, f)
        r = expect_exit(2, ["submit", path, "-o", os.path.join(tmp, "a.png"), "--server",
                            "http://127.0.0.1:9"])
        check(r.stderr.startswith("pbgi: buffers[0].uri") and message in r.stderr,
              "%s: %r" % (uri, r.stderr))


def start_daemon(tmp):
    sys.path.insert(0, os.path.join(ARGS.source, "tests", "server"))
    import harness
    return harness.Daemon(ARGS.pbgid, tmp).start()


def test_daemon(tmp):
    """Against a real pbgid: submit packs a .gltf with an external buffer and texture into a GLB
    and renders
    what `pbgi render` renders (bit-identical), follows /events without polling the job, writes
    no \\r into a redirected stderr; `pbgi wait` and `pbgi get` finish what another client
    submitted; a canceled job makes both exit 1; `get -o x.jpg` is refused before any request."""
    scene = external_gltf(tmp)
    d = start_daemon(tmp)
    try:
        server = ["--server", "http://127.0.0.1:%d" % d.port]
        opts = ["--width", "24", "--height", "20", "--preset", "draft", "--set",
                "surfel_count=2000"]
        local, remote = os.path.join(tmp, "local.exr"), os.path.join(tmp, "remote.exr")
        expect_exit(0, ["render", scene, "-o", local, "--threads", "1"] + opts)
        with open(os.path.join(tmp, "stderr.txt"), "w") as err:
            r = subprocess.run([ARGS.pbgi, "submit", scene, "-o", remote] + opts + server,
                               stderr=err, stdout=subprocess.PIPE, timeout=100)
        with open(os.path.join(tmp, "stderr.txt")) as f:
            text = f.read()
        print(text)
        check(r.returncode == 0, "submit exited %d: %s" % (r.returncode, text))
        check("\r" not in text and "\033" not in text, "progress in a file: %r" % text)
        check("packed into a GLB" in text, "not packed: %r" % text)
        m = json.loads(expect_exit(0, ["compare", remote, local, "--json"]).stdout)
        check(m["rmse"] == 0, "daemon and local renders differ: %s" % m)
        # The daemon's EXR carries the CLI's header: the same settings, camera and software.
        with open(remote, "rb") as f:
            ra = exr_header(f.read())
        with open(local, "rb") as f:
            la = exr_header(f.read())
        for name in ("worldToCamera", "worldToNDC", "samplesPerPixel", "software"):
            check(ra.get(name) == la.get(name), "daemon header %s: %r vs %r"
                  % (name, ra.get(name), la.get(name)))
        check(json.loads(ra["pbgi.settings"][1].decode()) ==
              json.loads(la["pbgi.settings"][1].decode()), "daemon header settings")
        check(len(ra["pbgi.sceneId"][1]) == 64, "daemon scene id %r" % (ra.get("pbgi.sceneId"),))
        job = [l.split()[1] for l in text.splitlines() if l.startswith("job ")][0]
        log = d.log()
        polls = log.count("GET /v1/jobs/%s ->" % job)
        streams = log.count("GET /v1/jobs/%s/events ->" % job)
        check(polls == 0 and streams == 1, "%d polls, %d event streams:\n%s"
              % (polls, streams, log))

        # Jobs submitted by someone else: wait and get finish them.
        with open(os.path.join(ARGS.source, "examples", "cornell_small.gltf"), "rb") as f:
            up = d.upload(f.read(), "model/gltf+json")
        check(up.status in (200, 201), "upload: %r" % up)
        sid = up.json()["id"]
        slow = d.submit(sid, width=200, height=200, outputs=["png"],
                        settings={"method": "pathtrace", "spp": 256, "bounces": 4})["id"]
        quick = d.submit(sid, width=16, height=16, outputs=["png"],
                         settings={"preset": "draft"})["id"]
        # quick waits behind slow (one worker): cancel it while queued.
        expect_exit(0, ["cancel", quick] + server)
        r = expect_exit(1, ["wait", quick] + server)
        check(r.stdout.split() == [quick, "canceled"], "wait: %r" % r.stdout)
        expect_exit(1, ["get", quick, "-o", os.path.join(tmp, "q.png")] + server)
        expect_exit(0, ["cancel", slow] + server)
        job2 = d.submit(sid, width=16, height=12, outputs=["png", "exr"],
                        settings={"preset": "draft"})["id"]
        got = os.path.join(tmp, "got.png")
        r = expect_exit(0, ["get", job2, "-o", got] + server)
        with open(got, "rb") as f:
            check(f.read(8) == PNG_MAGIC, "get wrote no PNG")
        r = expect_exit(0, ["wait", job2, "--progress=json"] + server)
        check(r.stdout.split() == [job2, "completed"], "wait: %r" % r.stdout)
        expect_exit(0, ["get", job2, "-o", os.path.join(tmp, "got.exr"), "-q"] + server)
        r = expect_exit(2, ["get", job2, "-o", os.path.join(tmp, "got.jpg")] + server)
        check("unknown image format" in r.stderr, "get x.jpg: %r" % r.stderr)
        expect_exit(2, ["wait", "0" * 32] + server)
        left = [n for n in os.listdir(tmp) if n.endswith(".part")]
        check(not left, "partial downloads left: %s" % left)
    finally:
        d.stop()


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgi", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--version", required=True)
    ap.add_argument("--pbgid", default="")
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
