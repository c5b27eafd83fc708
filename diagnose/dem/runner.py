"""Every DEM run of a calibration or diagnosis goes through :class:`Runner`: cached by content, the rest
sent to a Dask cluster (``dask.distributed``), a progress bar over runs.

By default a ``LocalCluster`` with one single-threaded worker process per core is started on first use
(``scheduler=ADDRESS`` connects to an existing cluster instead: the way a user with many specimens outgrows
one machine; the specimen arrays travel with each task, so workers need no shared disk). A run that blows up
(:class:`~asphalt_dem.errors.SimulationError`) or is refused (:class:`~asphalt_dem.errors.InputError`, e.g. an
unstable time step) comes back as a *refused point* ``{"status": "refused", "reason": …}``, never a crash.

Every result says which code made it (``code_version``: :func:`diagnose.dem.cache.code_version`, computed on the
worker that ran it); the cache reuses a run only for the same code (unless ``ASPHALT_DEM_CACHE_CODE=ignore``,
:func:`diagnose.dem.cache.code_policy`). A worker whose code differs from this process's (a remote cluster on
another version) is said once on stderr and counted (``code_json``): its runs are kept under its own code version.
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass

from .cache import RunCache, code_policy, code_version, run_key


@dataclass
class Job:
    spec: object  # Specimen
    spec_hash: str
    params: dict  # resolved parameter set
    settings: dict  # test settings
    test: str = "itt"

    @property
    def key(self):
        return run_key(self.spec_hash, self.params, self.settings)


def execute(test_name, spec, params, settings):
    """Run one virtual test; a refusal is a result with its reason (runs on a worker)."""
    import time as _t

    from asphalt_dem.errors import InputError, SimulationError

    from .protocol import get_test

    # the code that makes the run, fingerprinted before it runs (once per worker process): labelled after the run,
    # a source edit landing during a worker's first run would have named old results by the new code
    code = code_version(test_name)
    t0, c0 = _t.perf_counter(), _t.process_time()
    try:
        r = get_test(test_name, itt_options=settings.get("itt_options")).simulate(spec, params, settings)
        r["status"] = "ok"
    except SimulationError as e:
        r = {"status": "refused", "reason": f"blow-up: {e}"}
    except InputError as e:
        r = {"status": "refused", "reason": f"refused input: {e}"}
    except FloatingPointError as e:
        r = {"status": "refused", "reason": f"floating-point error: {e}"}
    r["wall_s"] = _t.perf_counter() - t0
    r["cpu_s"] = _t.process_time() - c0  # the run's own CPU time: what it costs on an idle core
    r["code_version"] = code  # the code that made it, as this worker has it (the cache's key)
    return r


class Runner:
    """Runs batches of :class:`Job` through the cache and Dask.

    ``cache``: a folder (or None for memory only; ``False``: no cache at all, every run asked for is run — the
    benchmark's reference); ``scheduler``: a Dask scheduler address (None: a LocalCluster of ``n_workers``
    single-threaded processes, default: the machine's cores); ``progress``: a tqdm bar over runs on stderr.

    ``stats``: runs, cache hits, refused runs, wall time in batches; ``stages``: the same per stage (the part
    of each batch's ``desc`` before ": ", e.g. ``base``, ``score candidates``, ``refit +interface:rap``) with the
    workers' summed run time (``run_s``) and CPU time (``cpu_s``), the runs' explicit steps (``steps``) and why
    they stopped (``stops``: {fraction | travel | steps | refused: count}, :func:`_stop_kind`).
    """

    def __init__(self, cache=None, scheduler=None, n_workers=None, progress=True, client=None):
        self.cache = cache if isinstance(cache, RunCache) else RunCache(None if cache is False else cache,
                                                                         enabled=cache is not False)
        self.scheduler = scheduler
        self.n_workers = n_workers or (os.cpu_count() or 1)
        self.progress = progress
        self._client = client
        self._cluster = None
        self._own = client is None
        self.stats = {"runs": 0, "cache_hits": 0, "refused": 0, "run_wall_s": 0.0, "batches": 0}
        self.stages = {}
        self.cache_code = code_policy()  # check | ignore (ASPHALT_DEM_CACHE_CODE), said loudly when ignore
        self.code = {}  # test -> this process's code version
        self.code_stats = {"cache_hits_other_code": 0, "runs_other_worker_code": 0}

    def code_json(self, test=None):
        """The output JSON's ``code_version``: the fingerprint of the code the runs went through (one test:
        its string; several: {test: string}), how many source modules it covers, the cache policy
        (``check`` | ``ignore``) and the runs reused from other code or made by a worker on other code."""
        from .cache import code_modules

        tests = [test] if test else (sorted(self.code) or ["itt"])
        fp = {t: code_version(t) for t in tests}
        n = {t: len(code_modules(t)) for t in tests}
        one = len(tests) == 1
        return {"fingerprint": fp[tests[0]] if one else fp, "modules": n[tests[0]] if one else n,
                "cache_code": self.cache_code, **self.code_stats}

    # ---- the cluster
    def client(self):
        if self._client is None:
            from dask.distributed import Client, LocalCluster

            if self.scheduler:
                self._client = Client(self.scheduler)
            else:
                self._cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                             dashboard_address=":0", silence_logs=40)
                self._client = Client(self._cluster)
        return self._client

    def worker_peak_rss_mb(self):
        """{worker: peak resident memory (MB)} of the cluster's workers (None before it started)."""
        if self._client is None:
            return None
        return self._client.run(_peak_rss_mb)

    def close(self):
        if self._own:
            if self._client is not None:
                self._client.close()
            if self._cluster is not None:
                self._cluster.close()
        self._client = self._cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- running
    def run(self, jobs, desc="DEM runs"):
        """Results of ``jobs`` in order (dicts with ``status`` ok | refused)."""
        jobs = list(jobs)
        keys = [j.key for j in jobs]
        out = [None] * len(jobs)
        todo = {}
        st = self.stages.setdefault(desc.split(": ", 1)[0], {"batches": 0, "jobs": 0, "runs": 0, "cache_hits": 0,
                                                             "refused": 0, "wall_s": 0.0, "run_s": 0.0,
                                                             "cpu_s": 0.0, "steps": 0, "stops": {}})
        st["batches"] += 1
        st["jobs"] += len(jobs)
        t_batch = time.perf_counter()
        for j in jobs:
            if j.test not in self.code:
                self.code[j.test] = code_version(j.test)
        for i, k in enumerate(keys):
            code = self.code[jobs[i].test]
            r = self.cache.get(k, code, any_code=self.cache_code == "ignore")
            if r is not None:
                if r.get("code_version") != code:
                    self.code_stats["cache_hits_other_code"] += 1
                out[i] = r
                self.stats["cache_hits"] += 1
                st["cache_hits"] += 1
            else:
                todo.setdefault(k, []).append(i)
        self.stats["batches"] += 1
        if todo:
            bar = None
            if self.progress:
                from tqdm import tqdm

                bar = tqdm(total=len(jobs), initial=len(jobs) - sum(len(v) for v in todo.values()), desc=desc,
                           unit="run", file=sys.stderr, leave=False,
                           mininterval=0.5 if sys.stderr.isatty() else 10.0)
            from dask.distributed import as_completed

            cl = self.client()
            futs = {}
            for k, idx in todo.items():
                j = jobs[idx[0]]
                # (the Dask key names the code too: a cluster still holding other code's result never returns it)
                f = cl.submit(execute, j.test, j.spec, j.params, j.settings, key=f"dem-{k}-{self.code[j.test]}",
                              pure=False)
                futs[f] = k
            t0 = time.perf_counter()
            try:
                for f in as_completed(list(futs)):
                    k = futs[f]
                    r = f.result()
                    if r.get("code_version") != self.code[jobs[todo[k][0]].test]:
                        self.code_stats["runs_other_worker_code"] += 1
                        if self.code_stats["runs_other_worker_code"] == 1:
                            print(f"asphalt-dem: WARNING: a Dask worker runs other code than this process "
                                  f"(code version {r.get('code_version')} there, {self.code[jobs[todo[k][0]].test]} "
                                  "here): its runs are cached under its own version", file=sys.stderr)
                    self.cache.put(k, r)
                    self.stats["runs"] += 1
                    self.stats["refused"] += r.get("status") != "ok"
                    st["runs"] += 1
                    st["refused"] += r.get("status") != "ok"
                    st["run_s"] += float(r.get("wall_s", 0.0))
                    st["cpu_s"] += float(r.get("cpu_s", 0.0))
                    st["steps"] += int(r.get("steps", 0))
                    why = _stop_kind(r)
                    st["stops"][why] = st["stops"].get(why, 0) + 1
                    for i in todo[k]:
                        out[i] = r
                    if bar is not None:
                        bar.update(len(todo[k]))
            finally:
                if bar is not None:
                    bar.close()
            self.stats["run_wall_s"] += time.perf_counter() - t0
        st["wall_s"] += time.perf_counter() - t_batch
        return out


def _stop_kind(r):
    """Why a run ended, in a word: ``fraction`` (its load fell below the stop fraction past its peak: past the
    measured post-peak points), ``travel`` (the travel cap past the last measured displacement), ``steps``,
    ``refused``."""
    if r.get("status") != "ok":
        return "refused"
    s = r.get("stop_reason", "")
    return "fraction" if s.startswith("load fell") else "travel" if s.startswith("plate travel") else \
        "steps" if s.startswith("reached max_steps") else (s or "?")


def _peak_rss_mb():
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
