"""The DGNav planner: instruction + panoramas + topological map -> scores over STOP and ghosts.

Tokens per sample: ``[STOP, visited_1 .. visited_P, ghost_1 .. ghost_G]``
(:mod:`dgnav.model.planner_inputs`).

1. Text: frozen MiniLM word features (B, L, 384), taken from MiniLM's hidden state
   ``text_layer`` (0 = its embedding layer; see :mod:`dgnav.model.encoders`) -> Linear + LN -> ``text_layers``
   transformer layers -> W (B, L, D); W_L = masked mean of W.
2. Panoramas: :class:`~dgnav.model.panorama.PanoramaEncoder` over cached view features;
   visited token = mean of its panorama tokens, ghost token = mean of its candidate-view tokens.
3. Graph tokens = token + Linear(position features, 7) + type embedding, then LN. The position
   features p (docs/design.md 2.5): sin / cos of relative heading and elevation, Euclidean distance / 30,
   path distance / 30, step id / 10 -- computed on the agent side.
   Options of ours, off by default (a sentence on each in :class:`PlannerConfig`):
   - ``metric_positions``: distances / 3 m and no bearing at the agent's own place
     (:func:`~dgnav.model.planner_inputs.metric_positions`);
   - ``sub_instruction_pointer`` (:mod:`dgnav.model.sub_instruction`) adds to the tokens' scores.
   Options that measured no better than off were removed (docs/findings.md, "Options removed from
   the core").
4. :class:`~dgnav.model.graph_transformer.DynamicGraphTransformer` with the distance matrix.
5. A 2-layer head scores every token; visited and padding tokens are masked to -inf, so only
   STOP and ghosts can be chosen.

``PlannerConfig.preset("baseline")`` (E_sem and E_inst off) is ETPNav's planner.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import torch
from torch import nn

from dgnav.devices import resolve_device
from dgnav.errors import ConfigError
from dgnav.model.graph_transformer import DynamicGraphTransformer
from dgnav.model.panorama import PanoramaEncoder, ghost_tokens, visited_tokens
from dgnav.model.planner_inputs import (
    NODE_GHOST,
    NODE_PAD,
    NODE_STOP,
    POS_FEATURES,
    PlannerInputs,
    masked_mean,
    metric_positions,
)
from dgnav.model.sub_instruction import SubInstructionPointer
from dgnav.validation import check_field_types

OFF_BY_DEFAULT = ("metric_positions", "sub_instruction_pointer")
KIND = "planner"  # the kind of its checkpoints (dgnav.checkpoint)


@dataclass(frozen=True)
class PlannerConfig:
    hidden: int = 128  # the CPU size of the quick profile (docs/design.md 2.2, "Sizes")
    heads: int = 4
    graph_layers: int = 2
    text_layers: int = 1
    pano_layers: int = 1
    text_dim: int = 384  # MiniLM
    text_layer: int = 0  # MiniLM hidden state of the word features (0 = embeddings, -1 = last layer)
    view_dim: int = 256  # the view encoder's feature_dim
    dropout: float = 0.1
    use_esem: bool = True
    use_einst: bool = True
    omega_init: float = 0.1
    node_gating: bool = False
    geo_dropout_p: float = 0.0
    esem_hidden: int | None = 64  # E_sem MLP width; None = hidden (the paper). Its cost grows as N^2 width^2
    metric_positions: bool = False  # distances / 3 m, no bearing at the own place (planner_inputs.metric_positions)
    sub_instruction_pointer: bool = False  # point at the current sub-instruction (dgnav.model.sub_instruction)

    def __post_init__(self):
        check_field_types(self)
        if self.hidden < 1 or self.heads < 1 or (self.esem_hidden is not None and self.esem_hidden < 1):
            raise ConfigError(f"PlannerConfig needs hidden, heads and esem_hidden (or None) >= 1, got "
                              f"{self.hidden}, {self.heads}, {self.esem_hidden}")
        if self.hidden % self.heads or self.hidden % 2:
            raise ConfigError(f"PlannerConfig.hidden ({self.hidden}) must be even and divide by heads ({self.heads})")
        if min(self.graph_layers, self.text_dim, self.view_dim) < 1 or min(self.text_layers, self.pano_layers) < 0:
            raise ConfigError("PlannerConfig needs graph_layers, text_dim, view_dim >= 1 and text/pano layers >= 0")
        if self.text_layer < -1:
            raise ConfigError(f"PlannerConfig.text_layer must be >= -1 (-1 = MiniLM's last), got {self.text_layer}")
        if not 0 <= self.geo_dropout_p <= 1 or not 0 <= self.dropout < 1:
            raise ConfigError("PlannerConfig needs geo_dropout_p in [0, 1] and dropout in [0, 1)")

    @classmethod
    def preset(cls, name: str, **overrides) -> PlannerConfig:
        """"dgnav" (the defaults: the CPU size, 1.13M parameters), "baseline" (ETPNav: no E_sem / E_inst),
        "medium" (hidden 256, 4 graph / 2 text / 2 panorama layers, 8.3M: the CPU size until
        2026-12-23, kept for the experiments measured at it), "paper" (hidden 768, for GPUs)."""
        presets = {"dgnav": {}, "baseline": {"use_esem": False, "use_einst": False},
                   "medium": {"hidden": 256, "graph_layers": 4, "text_layers": 2, "pano_layers": 2},
                   "paper": {"hidden": 768, "heads": 12, "graph_layers": 4, "text_layers": 3, "pano_layers": 2,
                             "esem_hidden": None}}
        if name not in presets:
            raise ConfigError(f"unknown planner preset {name!r}; choose from {sorted(presets)}")
        return replace(cls(), **{**presets[name], **overrides})

    def to_dict(self) -> dict:
        """The config as saved; the options of ours in :data:`OFF_BY_DEFAULT` are left out while off,
        so planners saved before they existed still match."""
        return {k: v for k, v in asdict(self).items() if v or k not in OFF_BY_DEFAULT}


class DGNavPlanner(nn.Module):
    def __init__(self, config: PlannerConfig | None = None):
        super().__init__()
        self.config = c = config or PlannerConfig()
        self.text_proj = nn.Sequential(nn.Linear(c.text_dim, c.hidden), nn.LayerNorm(c.hidden))
        block = nn.TransformerEncoderLayer(c.hidden, c.heads, 4 * c.hidden, c.dropout, batch_first=True)
        self.text = nn.TransformerEncoder(block, c.text_layers, enable_nested_tensor=False) if c.text_layers else None
        self.panorama = PanoramaEncoder(c.view_dim, c.hidden, c.heads, c.pano_layers, c.dropout)
        self.stop_token = nn.Parameter(torch.zeros(c.hidden))
        self.pos_proj = nn.Linear(POS_FEATURES, c.hidden)
        self.type_emb = nn.Embedding(4, c.hidden)
        self.token_norm = nn.LayerNorm(c.hidden)
        self.pointer = SubInstructionPointer(c.hidden) if c.sub_instruction_pointer else None
        self.drop = nn.Dropout(c.dropout)
        self.graph = DynamicGraphTransformer(
            c.hidden, c.heads, c.graph_layers, dropout=c.dropout, use_esem=c.use_esem, use_einst=c.use_einst,
            omega_init=c.omega_init, node_gating=c.node_gating, geo_dropout_p=c.geo_dropout_p,
            esem_hidden=c.esem_hidden)
        self.head = nn.Sequential(nn.Linear(c.hidden, c.hidden), nn.ReLU(), nn.LayerNorm(c.hidden),
                                  nn.Linear(c.hidden, 1))

    def encode_text(self, words: torch.Tensor, word_valid: torch.Tensor):
        w = self.text_proj(words)
        if self.text is not None:
            w = self.text(w, src_key_padding_mask=~word_valid)
        return w, masked_mean(w, word_valid)  # (B, L, D), (B, D)

    def input_tokens(self, x: PlannerInputs, cache: dict | None = None):
        """The steps' words (B, L, D), their mask (B, L), pooled words W_L (B, D) and the graph
        transformer's input tokens v0 (B, N, D) (steps 1-3 of the module doc; ``cache`` as :meth:`forward`)."""
        b = x.node_type.shape[0]
        if cache is not None and (self.training or x.words.shape[0] != 1
                                  or len(x.views) < len(cache.get("pano", ()))):
            raise ValueError("the planner cache is for one episode's steps in eval mode (one group, "
                             "panoramas only appended)")
        if cache is not None and "text" in cache:
            group_words, group_pooled = cache["text"]
        else:
            group_words, group_pooled = self.encode_text(x.words, x.word_valid)  # once per group
        words, word_valid = group_words[x.step_group], x.word_valid[x.step_group]  # (B, L, D), (B, L)
        pooled = group_pooled[x.step_group]  # (B, D)
        done = cache.get("pano") if cache is not None else None
        if done is None:
            pano = self.panorama(x.views[None])[0]  # (U, 12, D): each panorama once
        elif len(x.views) > len(done):  # panoramas are independent: encode only the new ones
            pano = torch.cat([done, self.panorama(x.views[len(done):][None])[0]])
        else:
            pano = done
        if cache is not None:
            cache["text"], cache["pano"] = (group_words, group_pooled), pano
        tokens = torch.cat([self.stop_token.expand(b, 1, -1), visited_tokens(pano)[x.visited_index],
                            ghost_tokens(pano, x.ghost_sources, x.ghost_source_valid)], dim=1)  # (B, N, D)
        if tokens.shape[1] != x.node_type.shape[1]:
            raise ValueError(f"{tokens.shape[1]} tokens but node_type has {x.node_type.shape[1]}")
        pos = metric_positions(x.pos_features) if self.config.metric_positions else x.pos_features
        tokens = tokens + self.pos_proj(pos) + self.type_emb(x.node_type)
        return words, word_valid, pooled, self.drop(self.token_norm(tokens))

    def forward(self, x: PlannerInputs, return_maps: bool = False, cache: dict | None = None) -> dict:
        """Scores over [STOP, visited, ghosts]. ``cache`` (a dict kept by the caller across one
        episode's steps, eval mode, one group whose panoramas are only ever appended) keeps the
        encoded instruction and panoramas, so each is encoded once per episode, not per step."""
        words, word_valid, pooled, v0 = self.input_tokens(x, cache)
        valid = x.node_type != NODE_PAD
        v, maps = self.graph(v0, valid, x.dist_m, words, word_valid, pooled, return_maps)
        logits = self.head(v).squeeze(-1)  # (B, N)
        out = {}
        if self.pointer is not None:
            out["pointer_logits"], match = self.pointer(v[:, 0], words, word_valid, v0)
            logits = logits + match
        choosable = (x.node_type == NODE_STOP) | (x.node_type == NODE_GHOST)
        out |= {"logits": logits.masked_fill(~choosable, float("-inf")), "tokens": v}
        if return_maps:
            out["maps"] = maps
        return out

    def param_groups(self, lr: float, omega_lr: float) -> list[dict]:
        """Optimizer groups: the omegas get their own learning rate (docs/design.md 2.2)."""
        omega_ids = {id(p) for p in self.graph.omegas()}
        rest = [p for p in self.parameters() if id(p) not in omega_ids and p.requires_grad]
        return [{"params": rest, "lr": lr}, {"params": self.graph.omegas(), "lr": omega_lr}]

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())


def load_planner(path: str | Path, device="cpu") -> DGNavPlanner:
    """A trained planner from its checkpoint, on ``device`` (a :mod:`dgnav.devices` setting), in eval mode."""
    from dgnav.checkpoint import load_checkpoint, model_config

    device = resolve_device(device)
    ckpt = load_checkpoint(path, KIND, map_location=device)
    # planners saved before text_layer existed read MiniLM's last layer
    config = replace(PlannerConfig(), **{"text_layer": -1, **model_config(ckpt, PlannerConfig, path)})
    model = DGNavPlanner(config).to(device)
    model.load_state_dict(ckpt["model"])
    return model.eval()
