import math

import pytest
import torch

from dgnav.model.edge_fusion import DynamicEdgeFusion, GeometricEdge, InstructionEdge, SemanticEdge
from dgnav.model.graph_transformer import (
    DynamicGraphTransformer,
    GraphAwareSelfAttention,
    NodeGate,
    annealed_geo_dropout,
)


@pytest.mark.parametrize("heads", [1, 2])
def test_gasa_equals_biased_attention_by_hand_on_three_nodes(heads):
    # hidden 4, d_k = 4 / heads: each head uses its own d_k columns of q, k, v, scales by sqrt(d_k),
    # adds the shared bias, and the heads' outputs are concatenated per token before the out map.
    torch.manual_seed(0)
    att = GraphAwareSelfAttention(hidden=4, heads=heads, dropout=0.0)
    x = torch.randn(1, 3, 4)
    bias = torch.tensor([[[0.0, -1.0, 2.0], [0.5, 0.0, -0.5], [1.0, 1.0, 0.0]]])
    out, attn = att(x, bias, torch.ones(1, 3, dtype=torch.bool))
    w, bvec = att.qkv.weight, att.qkv.bias
    q, k, v = (x[0] @ w[i * 4:(i + 1) * 4].T + bvec[i * 4:(i + 1) * 4] for i in range(3))
    d_k, outs = 4 // heads, []
    for h in range(heads):
        s = slice(d_k * h, d_k * (h + 1))
        a = torch.softmax(q[:, s] @ k[:, s].T / math.sqrt(d_k) + bias[0], dim=-1)
        assert torch.allclose(attn[0, h], a, atol=1e-6)
        outs.append(a @ v[:, s])
    expected = torch.cat(outs, dim=-1) @ att.out.weight.T + att.out.bias
    assert torch.allclose(out[0], expected, atol=1e-5)


def test_with_both_terms_off_the_bias_is_e_geo_only():
    fusion = DynamicEdgeFusion(hidden=8, use_esem=False, use_einst=False)
    e_geo = torch.randn(2, 3, 3)
    e, terms = fusion(torch.randn(2, 3, 8), torch.randn(2, 8), e_geo)
    assert torch.equal(e, e_geo) and set(terms) == {"E_geo", "E"}


def test_omegas_zero_removes_esem_and_einst():
    torch.manual_seed(1)
    fusion = DynamicEdgeFusion(hidden=8, omega_init=0.0)
    e_geo = torch.randn(1, 4, 4)
    e, terms = fusion(torch.randn(1, 4, 8), torch.randn(1, 8), e_geo)
    assert torch.allclose(e, e_geo) and set(terms) == {"E_geo", "E_sem", "E_inst", "E"}


@pytest.mark.parametrize("use_esem, use_einst, names", [(True, True, ["sem", "inst"]), (False, True, ["inst"]),
                                                         (True, False, ["sem"]), (False, False, [])])
def test_the_logged_omegas_are_each_layers_weights_of_the_terms_in_use(use_esem, use_einst, names):
    graph = DynamicGraphTransformer(hidden=8, heads=2, layers=2, use_esem=use_esem, use_einst=use_einst)
    with torch.no_grad():
        for i, omega in enumerate(graph.omegas()):
            omega.copy_(torch.tensor([0.25 + i, -0.5 - i]))
    expected = {"sem": lambda i: 0.25 + i, "inst": lambda i: -0.5 - i}
    assert graph.omega_values() == {f"omega_{n}_l{i}": expected[n](i) for i in range(2) for n in names}
    assert list(graph.omega_values()) == [f"omega_{n}_l{i}" for i in range(2) for n in names]


def inst_relevance_by_hand(edge, v, t):
    """w_i = tanh(MLP([v_i ; W_L])) for one example, from the MLP's weights (eq. 6)."""
    lin1, lin2 = edge.mlp[0], edge.mlp[2]
    return torch.stack([torch.tanh(torch.relu(torch.cat([vi, t]) @ lin1.weight.T + lin1.bias) @ lin2.weight.T
                                   + lin2.bias).squeeze() for vi in v])


def sem_by_hand(edge, v):
    """E_sem(i, j) = tanh(MLP([v_i ; v_j])) for one example, the first layer as one 2D -> H map (eq. 4)."""
    w_full = torch.cat([edge.semantic.left.weight, edge.semantic.right.weight], dim=1)
    return torch.stack([torch.stack([torch.tanh(edge.semantic.rest(torch.cat([vi, vj]) @ w_full.T
                                                                   + edge.semantic.left.bias)).squeeze()
                                     for vj in v]) for vi in v])


def test_e_inst_is_the_outer_product_of_w():
    torch.manual_seed(2)
    edge = InstructionEdge(hidden=8)
    v, t = torch.randn(2, 5, 8), torch.randn(2, 8)
    got = edge(v, t)
    for b in range(2):
        w = inst_relevance_by_hand(edge, v[b], t[b])
        assert torch.allclose(got[b], torch.outer(w, w), atol=1e-6)
        assert torch.all(w.abs() <= 1) and w.std() > 0.01  # the nodes' relevances differ


def test_e_dynamic_is_e_geo_plus_omega_weighted_terms_by_hand_on_three_nodes():
    """Eq. 7 with omega_1 != omega_2, both nonzero: swapping the omegas or the terms fails."""
    torch.manual_seed(6)
    fusion = DynamicEdgeFusion(hidden=6)
    with torch.no_grad():
        fusion.omega.copy_(torch.tensor([0.7, -1.3]))
    v, t = torch.randn(1, 3, 6), torch.randn(1, 6)
    e_geo = torch.tensor([[[0.0, -0.4, 0.9], [-0.4, 0.0, 0.2], [0.9, 0.2, 0.0]]])
    e, terms = fusion(v, t, e_geo)
    e_sem = sem_by_hand(fusion, v[0])
    w = inst_relevance_by_hand(fusion.instruction, v[0], t[0])
    e_inst = torch.outer(w, w)
    assert (e_sem - e_inst).abs().max() > 0.1  # the terms differ, so swapping them would show
    expected = e_geo[0] + 0.7 * e_sem - 1.3 * e_inst
    assert torch.allclose(e[0], expected, atol=1e-6)
    assert torch.allclose(terms["E_sem"][0], e_sem, atol=1e-6) and torch.allclose(terms["E_inst"][0], e_inst,
                                                                                   atol=1e-6)
    assert torch.equal(terms["E"], e) and torch.equal(terms["E_geo"], e_geo)
    swapped = e_geo[0] - 1.3 * e_sem + 0.7 * e_inst  # omega_1 and omega_2 swapped
    assert not torch.allclose(e[0], swapped, atol=1e-2)


def test_e_sem_matches_the_mlp_on_concatenated_pairs():
    torch.manual_seed(3)
    edge = SemanticEdge(hidden=6)
    v = torch.randn(1, 3, 6)
    got = edge(v)
    for i in range(3):
        for j in range(3):
            w_full = torch.cat([edge.left.weight, edge.right.weight], dim=1)  # the 2D -> D first layer
            h = torch.cat([v[0, i], v[0, j]]) @ w_full.T + edge.left.bias
            assert torch.allclose(got[0, i, j], torch.tanh(edge.rest(h)).squeeze(), atol=1e-6)


def test_node_gate_starts_near_identity():
    v = torch.randn(3, 5, 16)
    assert torch.allclose(NodeGate(16)(v), v, rtol=1e-3, atol=1e-4)


def test_geometric_dropout_only_in_training():
    torch.manual_seed(4)
    args = dict(hidden=16, heads=2, layers=2, dropout=0.0)
    with_drop = DynamicGraphTransformer(**args, geo_dropout_p=1.0)
    without = DynamicGraphTransformer(**args, geo_dropout_p=0.0)
    without.load_state_dict(with_drop.state_dict())
    v, valid = torch.randn(1, 4, 16), torch.ones(1, 4, dtype=torch.bool)
    dist = torch.rand(1, 4, 4) * 30
    text = (torch.randn(1, 3, 16), torch.ones(1, 3, dtype=torch.bool), torch.randn(1, 16))
    with_drop.eval()
    without.eval()
    assert torch.allclose(with_drop(v, valid, dist, *text)[0], without(v, valid, dist, *text)[0])
    with_drop.train()
    without.train()
    out_drop = with_drop(v, valid, dist, *text)[0]
    assert not torch.allclose(out_drop, without(v, valid, dist, *text)[0])
    # p = 1 in training is the same as a distance matrix that E_geo maps to zero everywhere
    zero_geo = -without.geo.affine.bias.detach() / without.geo.affine.weight.detach() * 30.0
    assert torch.allclose(out_drop, without(v, valid, torch.full_like(dist, float(zero_geo)), *text)[0], atol=1e-5)


def test_annealing_schedule():
    assert annealed_geo_dropout(0, 100, 0.3) == 0.0
    assert annealed_geo_dropout(50, 100, 0.3) == pytest.approx(0.15)
    assert annealed_geo_dropout(500, 100, 0.3) == pytest.approx(0.3)


def test_gasa_padding_keys_get_no_attention_and_do_not_change_real_tokens():
    # valid = (T, T, F): no query attends to token 2, nothing is NaN, and tokens 0, 1 come out as
    # they would from the 2-token graph alone.
    torch.manual_seed(1)
    att = GraphAwareSelfAttention(hidden=4, heads=2, dropout=0.0)
    x = torch.randn(1, 3, 4)
    bias = torch.tensor([[[0.0, -1.0, 2.0], [0.5, 0.0, -0.5], [1.0, 1.0, 0.0]]])
    out, attn = att(x, bias, torch.tensor([[True, True, False]]))
    assert not torch.isnan(out).any() and not torch.isnan(attn).any()
    assert torch.all(attn[..., 2] == 0)
    ref, _ = att(x[:, :2], bias[:, :2, :2], torch.ones(1, 2, dtype=torch.bool))
    assert torch.allclose(out[0, :2], ref[0], atol=1e-6)


def test_e_geo_is_affine_in_distance_over_30_m():
    geo = GeometricEdge()
    with torch.no_grad():
        geo.affine.weight.fill_(1.0)
        geo.affine.bias.fill_(0.0)
    dist = torch.tensor([[[0.0, 15.0], [30.0, 60.0]]])
    assert torch.allclose(geo(dist), torch.tensor([[[0.0, 0.5], [1.0, 2.0]]]))
