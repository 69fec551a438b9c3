"""Report: the overview figure, summary.json and the terminal headline."""

import json
from pathlib import Path
import subprocess
import sys

from ft_formation.core.run_trace import Trace
from ft_formation.report.plot import plot_run
from ft_formation.report.summary import format_headline, write_summary
import numpy as np
import pytest

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def planar_trace(with_fault=True, n_agents=3, n_ticks=161, dt=0.05):
    """Return a trace of agents converging onto a triangle around a moving centre."""
    t = np.arange(n_ticks) * dt
    n, q = 4, 2
    x = np.zeros((n_agents, n_ticks, n))
    h = np.zeros_like(x)
    r = np.zeros((n_ticks, n))
    r[:, 0], r[:, 1], r[:, 2], r[:, 3] = t, 1.0, 0.5 * t, 0.5
    for a in range(n_agents):
        angle = 2 * np.pi * a / n_agents
        h[a, :, 0], h[a, :, 2] = 2 * np.cos(angle), 2 * np.sin(angle)
        x[a] = r + h[a] + np.exp(-t)[:, None] * (a + 1.0)
    f_true = np.zeros((n_agents, n_ticks, q))
    f_hat = np.zeros_like(f_true)
    if with_fault:
        f_true[1, t >= 4.0, 0] = -0.3
        f_hat[1] = f_true[1] * (1 - np.exp(-np.clip(t - 4.0, 0, None)))[:, None]
    mode = np.where(t < 3.0, 1, 2)[None, :].repeat(n_agents, axis=0)
    return Trace(name='planar', dt=dt, agent_ids=tuple(range(1, n_agents + 1)), t=t,
                 x=x, x_hat=x.copy(), h=h, r=r, u_cmd=np.zeros_like(f_true),
                 u=f_true.copy(), f_true=f_true, f_hat=f_hat, mode=mode,
                 used_stamp=[{} for _ in range(n_agents)],
                 links={'1->2': {'sent': 100, 'delivered': 90, 'dropped': 10,
                                 'expired': 0}},
                 switches=[(0.0, 1), (3.0, 2)])


def test_plot_run_writes_a_png(tmp_path):
    """Draw the figure with and without faults, and for a 1-D state."""
    for name, trace in (('fault', planar_trace()), ('nofault', planar_trace(False))):
        path = plot_run(trace, tmp_path / name / 'f.png', title=name)
        data = path.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 20_000
    one_d = planar_trace()
    for group in ('x', 'x_hat', 'h'):
        setattr(one_d, group, getattr(one_d, group)[..., :2])
    one_d.r = one_d.r[:, :2]
    assert plot_run(one_d, tmp_path / '1d.png').read_bytes().startswith(PNG_MAGIC)


def test_report_imports_neither_pyplot_nor_rclpy(tmp_path):
    """Plot and summarise in a fresh interpreter: no pyplot (global backend), no rclpy."""
    code = (
        'import sys\n'
        'sys.path.insert(0, %r)\n'
        'from test_report import planar_trace\n'
        'from ft_formation.report.summary import write_summary\n'
        'import ft_formation.report.bag\n'
        'write_summary(planar_trace(), %r)\n'
        'bad = [m for m in ("matplotlib.pyplot", "rclpy") if m in sys.modules]\n'
        'sys.exit(1 if bad else 0)\n') % (str(Path(__file__).parent), str(tmp_path))
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0, done.stderr
    assert (tmp_path / 'formation.png').is_file()


def test_write_summary_and_headline(tmp_path):
    """Write summary.json + formation.png; the JSON loads and the headline reads well."""
    out = tmp_path / 'run'
    summary = write_summary(planar_trace(), out, tau=lambda s: 0.0,
                            extra={'topic_counts': {'/a': np.int64(3)}, 'bag': 'x'})
    loaded = json.loads((out / 'summary.json').read_text())
    assert loaded == summary
    assert (out / 'formation.png').read_bytes().startswith(PNG_MAGIC)
    assert loaded['topic_counts'] == {'/a': 3}
    head = loaded['headline']
    assert head['switches'] == 1
    assert abs(head['loss_rate'] - 0.1) < 1e-12          # dropped / sent
    assert head['fault_rms_max'] > 0
    text = format_headline(loaded)
    assert 'planar' in text and 'settling time' in text and 'loss 10.0 %' in text
    assert len(text.splitlines()) >= 4


def test_headline_of_an_empty_run_says_n_a(tmp_path):
    """A run without data still gives a summary and a headline."""
    trace = planar_trace(False)
    trace.x[:] = np.nan
    summary = write_summary(trace, tmp_path)
    assert 'n/a' in format_headline(summary)
    assert format_headline({}).startswith('run ?')


@pytest.mark.parametrize('band', ['-1', '0', 'nan', 'inf'])
def test_a_bad_settling_band_is_one_line(band, capsys):
    from ft_formation import cli
    default = Path(__file__).resolve().parents[1] / 'params' / 'default.yaml'
    assert cli.main(['simulate', str(default), '--settle-band', band]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and '--settle-band' in err[0]
