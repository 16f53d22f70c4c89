"""A multi-node Ray cluster on this machine, for tests and benchmarks of the Ray backend: a head
and worker nodes, each a ``ray start --block`` process of its own, on the loopback only.

    with LocalRayCluster(tmp_dir) as cluster:
        node = cluster.add_node(num_cpus=1)
        ...  # --ray-address cluster.address
        cluster.kill_node(node)  # the node is lost, as a machine that dies

The head has no CPUs by default, so that tasks run on the worker nodes only and "n worker
nodes" means n nodes of work. Each node has its own temporary folder under ``tmp_dir`` (two
nodes of one machine that share one collide on their sockets). ``kill_node`` sends SIGKILL to the
node's ``ray start`` process and every process under it (its raylet and the raylet's workers,
which run in process groups of their own), found before any of them dies; nothing else on the
machine is touched. Closing the cluster ends all its nodes the same way and waits for them.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from trainers.backends.ray_tasks import LOOPBACK_IP, require_ray

START_TIMEOUT_S = 90.0


def _free_port(ip: str) -> int:
    with socket.socket() as s:
        s.bind((ip, 0))
        return int(s.getsockname()[1])


class LocalRayCluster:
    """A head (``head_cpus`` CPUs) on a free loopback port; :meth:`add_node` joins workers."""

    def __init__(self, tmp_dir: str | Path, head_cpus: int = 0, nice: int = 19):
        require_ray()
        if LOOPBACK_IP is None:
            raise RuntimeError("LocalRayCluster needs a Linux loopback (127.0.0.2)")
        self.tmp_dir = Path(tmp_dir)
        self.nice = nice
        self.ip = LOOPBACK_IP
        self.address = f"{self.ip}:{_free_port(self.ip)}"
        self.nodes: list[subprocess.Popen] = []
        self.head = self._start("head", ["--head", "--port", self.address.split(":")[1],
                                         "--num-cpus", str(head_cpus),
                                         "--include-dashboard=false"])

    def _start(self, name: str, args: list[str]) -> subprocess.Popen:
        ray = Path(sys.executable).with_name("ray")
        node_dir = self.tmp_dir / name
        node_dir.mkdir(parents=True, exist_ok=True)
        cmd = ["nice", "-n", str(self.nice), str(ray), "start", "--block",
               "--node-ip-address", self.ip, "--temp-dir", str(node_dir),
               "--disable-usage-stats", *args]
        with open(node_dir / "ray_start.log", "w") as log:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True)
        self.nodes.append(proc)
        self._wait_nodes(len(self.nodes), proc, name)
        return proc

    def _wait_nodes(self, n: int, proc: subprocess.Popen, name: str) -> None:
        """Until the cluster has ``n`` live nodes (``ray status`` from the outside, so that
        this process does not need to be a Ray driver)."""
        ray = Path(sys.executable).with_name("ray")
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                break
            out = subprocess.run([str(ray), "status", "--address", self.address],
                                 capture_output=True, text=True).stdout
            if out.count(" node_") >= n:
                return
            time.sleep(1.0)
        log = (self.tmp_dir / name / "ray_start.log").read_text()[-2000:]
        self.close()
        raise RuntimeError(f"ray node {name} did not join within {START_TIMEOUT_S:g} s; its log "
                           f"ends:\n{log}")

    def add_node(self, num_cpus: int = 1) -> subprocess.Popen:
        """Start and join a worker node of ``num_cpus`` CPUs; returns its process."""
        return self._start(f"node{len(self.nodes)}", ["--address", self.address,
                                                       "--num-cpus", str(num_cpus)])

    @staticmethod
    def processes(node: subprocess.Popen) -> list[Any]:
        """The node's ``ray start`` process and every live process under it (psutil)."""
        import psutil

        with contextlib.suppress(psutil.NoSuchProcess):
            root = psutil.Process(node.pid)
            return [root, *root.children(recursive=True)]
        return []

    def kill_node(self, node: subprocess.Popen) -> int:
        """SIGKILL the node and everything under it; returns how many processes were killed."""
        procs = self.processes(node)
        for p in procs:
            with contextlib.suppress(ProcessLookupError):
                os.kill(p.pid, signal.SIGKILL)
        node.wait(30)
        for p in procs[1:]:
            with contextlib.suppress(Exception):
                p.wait(30)
        return len(procs)

    def close(self) -> None:
        """End every node (the head last) and remove the temporary folders."""
        for node in reversed(self.nodes):
            if node.poll() is None:
                self.kill_node(node)
        self.nodes.clear()
        shutil.rmtree(self.tmp_dir, ignore_errors=True)

    def __enter__(self) -> LocalRayCluster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["LocalRayCluster"]
