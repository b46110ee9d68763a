"""A throwaway PostgreSQL 15 for the cluster tests: initdb in a temporary folder, run as a non-root
user (PostgreSQL refuses root; as root we run it as `nobody` through runuser), listening on
127.0.0.1 with its unix socket in the same folder. Standard library only."""
import os
import shutil
import socket
import subprocess
import time

PG_BIN = "/usr/lib/postgresql/15/bin"


class Unavailable(Exception):
    """PostgreSQL 15 is not installed here."""


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Postgres:
    def __init__(self, workdir):
        if not os.path.exists(os.path.join(PG_BIN, "initdb")):
            raise Unavailable("no %s/initdb (apt-get install postgresql-15)" % PG_BIN)
        self.dir = os.path.join(workdir, "pg")
        self.data = os.path.join(self.dir, "data")
        self.port = free_port()
        self.log_path = os.path.join(self.dir, "log")
        os.makedirs(self.dir)
        self.as_user = []
        if os.geteuid() == 0:
            # The folders above must be searchable by that user.
            p = workdir
            while p not in ("/", ""):
                os.chmod(p, os.stat(p).st_mode | 0o011)
                p = os.path.dirname(p)
            shutil.chown(self.dir, "nobody", "nogroup")
            self.as_user = ["runuser", "-u", "nobody", "--"]
        self._run([os.path.join(PG_BIN, "initdb"), "-D", self.data, "-U", "pbgi", "--auth=trust",
                   "-E", "UTF8", "--no-sync"])
        self.url = "postgresql://pbgi@127.0.0.1:%d/pbgi" % self.port

    def _run(self, cmd, check=True):
        r = subprocess.run(self.as_user + cmd, capture_output=True, text=True, timeout=120)
        if check and r.returncode != 0:
            raise RuntimeError("%s failed: %s %s" % (cmd[0], r.stdout, r.stderr))
        return r

    def start(self):
        opts = "-h 127.0.0.1 -p %d -k %s -c max_connections=200" % (self.port, self.dir)
        self._run([os.path.join(PG_BIN, "pg_ctl"), "-D", self.data, "-l", self.log_path, "-w",
                   "-t", "60", "-o", opts, "start"])
        if not getattr(self, "created", False):
            self._run([os.path.join(PG_BIN, "createdb"), "-h", "127.0.0.1", "-p", str(self.port),
                       "-U", "pbgi", "pbgi"])
            self.created = True
        return self

    def stop(self, mode="fast"):
        self._run([os.path.join(PG_BIN, "pg_ctl"), "-D", self.data, "-w", "-m", mode, "stop"],
                  check=False)

    def sql(self, query):
        """Rows of `query` as lists of strings (psql -At)."""
        r = subprocess.run([os.path.join(PG_BIN, "psql"), "-h", "127.0.0.1", "-p", str(self.port),
                            "-U", "pbgi", "-d", "pbgi", "-At", "-F", "\t", "-c", query],
                           capture_output=True, text=True, timeout=60)
        if r.returncode != 0:
            raise RuntimeError("psql: %s" % r.stderr)
        return [line.split("\t") for line in r.stdout.splitlines() if line]

    def log(self):
        try:
            with open(self.log_path) as f:
                return f.read()[-3000:]
        except OSError:
            return ""
