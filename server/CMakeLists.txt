# pbgid: the render daemon (filled in by the daemon issue).
