"""Tests of seed 004's scalable node-law certificate (design/node_law_certificate.py)."""

from pathlib import Path
import sys

from ft_formation.design import node_law_certificate as nl
from ft_formation.design import output_coupled_ftc_verified as v
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'scripts'))
from bench_design_output_coupled import case2  # noqa: E402, I100 (a script, by path)
from bench_design_scale import ring_machines, seed004_gains  # noqa: E402, I100

CLARABEL = ('CLARABEL',)


@pytest.fixture(scope='module')
def two_machines():
    """Case 2's machines, N = 2 (4 vertices: the vertex certificate runs in seconds)."""
    pb = case2(2)
    H, J1, _ = v.design_observer(pb, 2.0, 1e4)
    Kx, _, _ = v.design_state_feedback(pb.A, pb.B, 2.0, E0=v.agent_interaction_bound(pb))
    Ld, _ = v.design_coupling(pb, Kx, pb.alpha, 2.0)
    return pb, (Kx, Ld, H, J1)


def test_certificate_implies_every_vertex_inequality(two_machines):
    pb, gains = two_machines
    for box in ((0.0, 2.0), (1.0, 1.0)):
        cert = nl.certify_node_law(pb, *gains, d_box=box, solvers=CLARABEL)
        assert cert.feasible, cert.step.status
        assert 0.0 < cert.gamma < np.inf
        assert cert.step.margins['full N-agent inequality'] > 0
        # Lifted to Q = I (x) Q_0, P = I (x) P_0: the vertex certificate's inequalities
        # hold at every vertex with the same gamma (the implication of the module).
        margins = nl.vertex_margins(pb, *gains, box, cert.values)
        assert len(margins) == 4 and min(margins) > 0
    # Companion: the same values with a smaller gamma^2 break a vertex inequality.
    low = dict(cert.values, s=0.25 * cert.values['s'])
    assert min(nl.vertex_margins(pb, *gains, (1.0, 1.0), low)) < 0


def test_never_certifies_what_the_vertex_certificate_refutes(two_machines):
    pb, gains = two_machines
    for box in ((0.0, 8.0), (0.0, 30.0)):
        vertex = v.certify_closed_loop(pb, *gains, d_box=box)
        assert not vertex.feasible and vertex.eig_max > 0      # a vertex is not Hurwitz
        assert not nl.certify_node_law(pb, *gains, d_box=box, solvers=CLARABEL).feasible


def test_scalable_gamma_is_never_below_the_vertex_gamma(two_machines):
    pb, gains = two_machines
    box = (0.0, 2.0)
    cert = nl.certify_node_law(pb, *gains, d_box=box, solvers=CLARABEL)
    vertex = v.certify_closed_loop(pb, *gains, d_box=box)
    assert cert.feasible and vertex.feasible
    # It gives up full Q, P and the diagonal structure: its gamma can only be larger.
    assert cert.gamma >= vertex.gamma * (1.0 - 1e-4)


def test_size_does_not_grow_with_n():
    # Two small LMIs (lambda = 0 and lambda_max) whatever N: 2 BRLs + Q0, P0, T, tau.
    sizes = []
    for N in (3, 5):
        pb = case2(N)
        H, J1, _ = v.design_observer(pb, 2.0, 1e4)
        Kx, _, _ = v.design_state_feedback(pb.A, pb.B, 2.0, E0=v.agent_interaction_bound(pb))
        cert = nl.certify_node_law(pb, Kx, np.zeros((pb.m, pb.p)), H, J1, d_box=(0.0, 2.0),
                                   solvers=CLARABEL)
        assert cert.feasible, cert.step.status
        sizes.append(cert.step.sizes)
    assert sizes[0] == sizes[1] and len(sizes[0]) == 6


def test_the_same_small_lmis_give_the_same_verdict_at_every_n():
    # Rings of even N with one gain set: lambda_max = 2 and the per-agent interaction bound
    # are the same, so are the two small LMIs. With Clarabel then SCS solved as one list,
    # SCS's low-accuracy "optimal" minimum was taken at N = 6 and 12 and failed the
    # re-check (not certified), Clarabel's at N = 30 passed (gamma 16.88): each solver's
    # point is now re-checked in turn. Default solvers, as the design and the benchmark.
    gains = seed004_gains(ring_machines(6))
    certs = [nl.certify_node_law(ring_machines(N), *gains, d_box=(0.0, 2.0))
             for N in (6, 12, 30)]
    assert all(c.feasible for c in certs), [(c.step.solver, c.step.status) for c in certs]
    gammas = [c.gamma for c in certs]
    assert max(gammas) - min(gammas) < 1e-3 * min(gammas), gammas
    # Companion: a box four times as wide is not certified.
    wide = nl.certify_node_law(ring_machines(6), *gains, d_box=(0.0, 8.0))
    assert not wide.feasible and wide.gamma == float('inf')


@pytest.mark.parametrize('box', [(2.0, 1.0), (0.0, float('inf')), (float('nan'), 1.0)])
def test_bad_box_is_one_clear_error(two_machines, box):
    pb, gains = two_machines
    with pytest.raises(ValueError, match='d_box'):
        nl.certify_node_law(pb, *gains, d_box=box)


def test_a_box_it_cannot_certify(two_machines):
    # What it gives up: at d_i in [0, 3.8] the vertex certificate holds (gamma ~ 21; shown
    # by `python scripts/bench_design_scale.py --gap`, about a minute: too slow for the
    # suite), but no agent-identical Q_0, P_0 with the full-block multiplier exists.
    pb, gains = two_machines
    assert not nl.certify_node_law(pb, *gains, d_box=(0.0, 3.8), solvers=CLARABEL).feasible
    # Companion: a slightly narrower box is certified (the failure is the box, not the data).
    assert nl.certify_node_law(pb, *gains, d_box=(0.0, 3.3), solvers=CLARABEL).feasible


def test_design_certificate_key_bad_value_is_one_line(tmp_path, capsys):
    from ft_formation.cli import main
    import yaml
    src = Path(__file__).resolve().parents[1] / 'ft_formation/studies/liu2018/scenarios'
    data = yaml.safe_load((src / 'case2_verified.yaml').read_text())
    data['design']['certificate'] = 'bogus'
    for section in ('observer', 'controller'):       # gains files relative to the scenario
        sec = data[section]
        if 'file' in sec:
            sec['file'] = str(src / sec['file'])
        if isinstance(sec.get('gains'), dict) and 'file' in sec['gains']:
            sec['gains']['file'] = str(src / sec['gains']['file'])
    path = tmp_path / 'case2.yaml'
    path.write_text(yaml.safe_dump(data))
    assert main(['design', str(path), '--out', str(tmp_path / 'g.yaml')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'design.certificate' in err[0]
    with pytest.raises(ValueError, match='certificate'):
        v.design_verified(case2(2), law='node', certificate='bogus')


def test_verified_design_with_the_scalable_certificate():
    res = v.design_verified(case2(2), law='node', decay=2.0, observer_decay=2.0,
                            observer_gain_bound=1e4, d_box=(0.0, 2.0), certificate='scalable')
    assert res.feasible, res.reason
    assert res.certificate.step.name == 'certificate (scalable)'
    assert res.baseline.step.name.startswith('baseline') and res.certificate.eig_max < 0
