"""A vector of :class:`~dgnav.sim.env.NavEnv` in worker processes.

Each worker owns one environment (and its pybullet world) and answers commands over a pipe:
``reset(i, episode)``, ``act(i, action)``, ``observe(i)``, ``state(i)``; the ``*_all`` helpers
send to every worker first and then collect, so workers render in parallel. A command that
raises in a worker comes back as a :class:`~dgnav.errors.DgnavError` carrying the worker's
traceback; a worker that dies (killed, crashed) is reported with its exit code, never as a
bare ``EOFError``. Workers are started with the ``spawn`` method (pybullet is not fork-safe
across threads) and closed on ``close()`` or garbage collection.
"""

from __future__ import annotations

import multiprocessing as mp
import traceback

from dgnav.errors import DgnavError


def _worker(conn, scenes, config) -> None:
    from dgnav.sim.env import NavEnv

    env = NavEnv(scenes, config)
    try:
        while True:
            cmd, args = conn.recv()
            if cmd == "close":
                break
            try:
                if cmd == "reset":
                    obs, info = env.reset(options={"episode": args})
                    result = (obs, info)
                elif cmd == "act":
                    result = env.act(args)
                elif cmd == "observe":
                    result = env.observe()
                elif cmd == "state":
                    result = {"position": env.position.copy(), "heading_rad": env.heading_rad, "steps": env.steps,
                              "collisions": env.collisions, "done": env.done}
                else:
                    raise ValueError(f"unknown command {cmd!r}")
                conn.send(("ok", result))
            except Exception:  # sent to the parent with the traceback
                conn.send(("error", traceback.format_exc()))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        env.close()
        conn.close()


class VectorNavEnv:
    def __init__(self, scenes, num_envs: int, config=None):
        if num_envs < 1:
            raise DgnavError(f"VectorNavEnv needs num_envs >= 1, got {num_envs}")
        ctx = mp.get_context("spawn")
        self._conns, self._procs = [], []
        for _ in range(num_envs):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, dict(scenes), config), daemon=True)
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)
        self.num_envs = num_envs

    def _send(self, i: int, cmd: str, args=None) -> None:
        try:
            self._conns[i].send((cmd, args))
        except (BrokenPipeError, EOFError, OSError) as exc:
            raise self._dead(i) from exc

    def _recv(self, i: int):
        try:
            status, result = self._conns[i].recv()
        except (EOFError, OSError) as exc:
            raise self._dead(i) from exc
        if status == "error":
            raise DgnavError(f"VectorNavEnv worker {i} failed:\n{result}")
        return result

    def _dead(self, i: int) -> DgnavError:
        proc = self._procs[i]
        proc.join(timeout=1.0)
        return DgnavError(f"VectorNavEnv worker {i} (pid {proc.pid}) died with exit code {proc.exitcode}")

    def call(self, i: int, cmd: str, args=None):
        self._send(i, cmd, args)
        return self._recv(i)

    def reset(self, i: int, episode):
        return self.call(i, "reset", episode)

    def act(self, i: int, action: int):
        return self.call(i, "act", action)

    def observe(self, i: int):
        return self.call(i, "observe")

    def state(self, i: int) -> dict:
        return self.call(i, "state")

    def call_all(self, cmd: str, args_per_env) -> list:
        """Send one command to every worker, then gather (workers run in parallel)."""
        args_per_env = list(args_per_env)
        if len(args_per_env) != self.num_envs:
            raise DgnavError(f"call_all needs {self.num_envs} argument sets, got {len(args_per_env)}")
        for i, a in enumerate(args_per_env):
            self._send(i, cmd, a)
        return [self._recv(i) for i in range(self.num_envs)]

    def close(self) -> None:
        for conn, proc in zip(self._conns, self._procs):
            try:
                conn.send(("close", None))
            except (BrokenPipeError, EOFError, OSError):
                pass
            proc.join(timeout=5.0)
            if proc.is_alive():
                proc.terminate()
            conn.close()
        self._conns, self._procs = [], []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        if getattr(self, "_procs", None):
            self.close()
