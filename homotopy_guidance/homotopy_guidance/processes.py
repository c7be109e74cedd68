"""Child processes of the tools and the tests: a DDS domain of their own, the guidance node spawned
in a namespace of its own, and stopping a child started in a session of its own (a node and
whatever it spawned)."""

from __future__ import annotations

import os
import signal
import subprocess

TEST_DOMAINS = range(1, 102)
"""ROS_DOMAIN_IDs of a test run (tests/ros): 0, the default of every stray ROS process, is avoided."""
TOOL_DOMAINS = range(102, 202)
"""ROS_DOMAIN_IDs of a tool that spawns its node (replay, sim, demo, bench): apart from the tests'."""


def isolate_dds(domains: range, keep_domain: bool = False) -> dict[str, str]:
    """A DDS domain of this process's own, discovered on localhost only, set in ``os.environ``.

    The domain is picked from ``domains`` by the pid (unless ``keep_domain`` and the caller set
    one), so two runs on one machine do not see each other. Must run before rclpy creates its
    first context; children inherit it. Returns the variables set.
    """
    if not (keep_domain and "ROS_DOMAIN_ID" in os.environ):
        os.environ["ROS_DOMAIN_ID"] = str(domains[os.getpid() % len(domains)])
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_STATIC_PEERS", None)
    os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; conflicts with the above
    return {k: os.environ[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)
"""In order: a clean rclpy shutdown, then harder."""


def stop_process_group(proc: subprocess.Popen, timeout: float = 5.0) -> int:
    """Send STOP_SIGNALS to ``proc``'s process group, ``timeout`` seconds apart, until it exits.

    ``proc`` must have been started with ``start_new_session=True`` (its pid is its group).
    Returns its exit code.
    """
    for sig in STOP_SIGNALS:
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            continue
    return proc.wait()


# ------------------------------------------------------------------------------ the guidance node as a child
NODE_EXECUTABLE = "homotopy_guidance_node"
"""The console script the tools (live replay, sim, demo) spawn."""


class SpawnError(Exception):
    """The guidance node could not be started (not on PATH)."""


def unique_namespace(prefix: str) -> str:
    """A ROS namespace no other process uses (the second layer of isolation, after the domain)."""
    import uuid

    return f"/{prefix}_{uuid.uuid4().hex[:10]}"


def node_remaps(namespace: str) -> list[str]:
    """--ros-args that put every topic of the node, /clock and /diagnostics included, under ``namespace``.

    A private DDS domain alone is not enough on a shared machine: ids are picked from small
    ranges, and a stray node in the same domain would answer our states and read our /clock.
    """
    if not namespace:
        return []
    return ["-r", f"__ns:={namespace}", "-r", f"/clock:={namespace}/clock", "-r",
            f"/diagnostics:={namespace}/diagnostics"]


def absolute(namespace: str, topic: str) -> str:
    """``/clock`` or ``/diagnostics`` as remapped by :func:`node_remaps`."""
    return f"{namespace}{topic}" if namespace else topic


def spawn_node(params_file: str | None, namespace: str = "", sim_time: bool = True,
               log_path: os.PathLike | None = None) -> subprocess.Popen:
    """Start ``homotopy_guidance_node`` in a session of its own (output to ``log_path`` or a temp file).

    ``sim_time``: with ``use_sim_time:=true`` (the replay and the sim own the clock). The output
    is read back by :func:`stop_node`. SpawnError if the node is not on PATH.
    """
    import shutil
    import tempfile

    exe = shutil.which(NODE_EXECUTABLE)
    if exe is None:
        raise SpawnError(f"{NODE_EXECUTABLE} is not on PATH (make setup; source ros2_ws/activate)")
    argv = [exe, "--ros-args", *(["-p", "use_sim_time:=true"] if sim_time else []), *node_remaps(namespace)]
    if params_file:
        argv += ["--params-file", str(params_file)]
    log = open(log_path, "w+b") if log_path else tempfile.TemporaryFile()  # noqa: SIM115 -- closed by stop_node
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                            env=dict(os.environ), start_new_session=True)
    proc.log = log  # type: ignore[attr-defined]
    return proc


def stop_node(proc: subprocess.Popen) -> str:
    """Stop a node from :func:`spawn_node` (SIGINT, then harder); returns its output (for error messages)."""
    stop_process_group(proc)
    proc.log.flush()
    proc.log.seek(0)
    text = proc.log.read().decode(errors="replace")
    proc.log.close()
    return text
