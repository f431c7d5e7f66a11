"""Every auv_domp process uses one BLAS thread, whatever OPENBLAS_NUM_THREADS says."""

import os
import subprocess
import sys


def test_the_cli_runs_with_one_blas_thread():
    code = ('import threadpoolctl\n'
            'from auv_domp.cli import main\n'
            'main(["simulate", "--duration", "1", "--json"])\n'
            'info = [p for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]\n'
            'print(sorted({p["num_threads"] for p in info}))\n')
    env = {**os.environ, 'OPENBLAS_NUM_THREADS': '2', 'OMP_NUM_THREADS': '2'}
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == '[1]'


def test_sweep_workers_start_with_one_blas_thread(monkeypatch):
    # Asked of a worker itself: the thread pools it runs its tasks with.
    from threadpoolctl import threadpool_info

    from auv_domp.sweep import local_executor
    monkeypatch.setenv('OPENBLAS_NUM_THREADS', '2')
    executor = local_executor(1)
    try:
        info = executor.submit(threadpool_info).result(timeout=120)
    finally:
        executor.shutdown()
    blas = [p for p in info if p['user_api'] == 'blas']
    assert blas and {p['num_threads'] for p in blas} == {1}, blas
