"""Object tags (ours, off by default; ``PlannerConfig.object_tags``): what a view shows, named in words.

The instructions name landmarks ("walk past the brown desk ... wait by the grey armchair"), and
on this benchmark the words say where the goal is only together with what the map shows
(docs/findings.md, "The words alone do not place the goal"). The planner has to learn from
Stage A alone which view features go with which landmark words. The frozen view encoder already
names them: its pretraining heads predict the object categories and colours a view shows
(:mod:`dgnav.model.view_encoder`). Object tags put those predictions and the instruction in one
place, as detected object labels serve as anchors between image and text in vision-language
models (Oscar's object tags).

For the T = 18 + 11 tag names (``OBJECT_CATEGORIES`` then ``COLORS``) and a view feature f:

    p(f) = sigmoid(W_head f + b_head)                        (T,)  the encoder's heads, frozen
    c_{l,k} = cos(w_l, e_k)                                  w_l the planner's word features
                                                             e_k the mean word-piece feature of name k
    m_k = clamp((max_l c_{l,k} - 0.6) / 0.3, 0, 1)           is tag k named in the instruction
    r_k = l*_k / (L - 1), l*_k = argmax_l c_{l,k}            where (0 first word, 1 last)

A token's tag features are [p, p * m, p * m * r] (3T) with p averaged over its views (a visited
node: its panorama's 12; a ghost: its candidate views; STOP: 0), added to the token as
Linear(3T -> D) before the graph layers. The Linear starts at zero, so a new planner scores as it
did without tags. With MiniLM's embedding layer (``text_layer`` 0) a named tag's best word has
cosine 0.92-0.95 with its name, and unnamed tags at most 0.51 (measured on three generated
instructions), hence the 0.6 / 0.3 ramp.
"""

from __future__ import annotations

import torch
from torch import nn

from dgnav.model.panorama import ghost_tokens, visited_tokens
from dgnav.sim.semantics import COLORS, OBJECT_CATEGORIES

TAG_NAMES = tuple(OBJECT_CATEGORIES) + tuple(COLORS)
MENTION_FROM, MENTION_RAMP = 0.6, 0.3


def name_words(encoded) -> torch.Tensor:
    """(T, text_dim): the mean word-piece feature of each tag name, from its encoding (L, text_dim)
    with [CLS] first and [SEP] last (:class:`~dgnav.model.encoders.InstructionCache` of ``TAG_NAMES``)."""
    if len(encoded) != len(TAG_NAMES) or min(len(w) for w in encoded) < 3:
        raise ValueError(f"name_words needs the {len(TAG_NAMES)} tag names encoded with [CLS] and [SEP]")
    return torch.stack([torch.as_tensor(w[1:-1]).float().mean(0) for w in encoded])


class ObjectTags(nn.Module):
    """Frozen tag heads and tag-name features (buffers, filled by :meth:`load`) and the trained
    Linear that adds a token's tag features to it."""

    def __init__(self, view_dim: int, text_dim: int, hidden: int):
        super().__init__()
        t = len(TAG_NAMES)
        self.register_buffer("head_weight", torch.zeros(t, view_dim))
        self.register_buffer("head_bias", torch.zeros(t))
        self.register_buffer("name_words", torch.zeros(t, text_dim))  # unit rows e_k
        self.proj = nn.Linear(3 * t, hidden)
        nn.init.zeros_(self.proj.weight)
        nn.init.zeros_(self.proj.bias)

    @torch.no_grad()
    def load(self, view_encoder, name_words: torch.Tensor) -> None:
        """Copy ``view_encoder``'s category and colour heads; ``name_words`` (T, text_dim): the
        mean word-piece feature of each tag name, in the planner's text layer."""
        if name_words.shape != self.name_words.shape:
            raise ValueError(f"name_words must be {tuple(self.name_words.shape)}, got {tuple(name_words.shape)}")
        self.head_weight.copy_(torch.cat([view_encoder.category_head.weight, view_encoder.color_head.weight]))
        self.head_bias.copy_(torch.cat([view_encoder.category_head.bias, view_encoder.color_head.bias]))
        self.name_words.copy_(nn.functional.normalize(name_words.float(), dim=-1))

    def visible(self, views: torch.Tensor) -> torch.Tensor:
        """views (..., view_dim) -> p (..., T)."""
        return torch.sigmoid(views @ self.head_weight.T + self.head_bias)

    def named(self, words: torch.Tensor, word_valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """words (R, L, text_dim), word_valid (R, L) -> (m (R, T), r (R, T))."""
        cos = nn.functional.normalize(words, dim=-1) @ self.name_words.T  # (R, L, T)
        best, where = cos.masked_fill(~word_valid[..., None], -1.0).max(dim=1)  # (R, T)
        m = ((best - MENTION_FROM) / MENTION_RAMP).clamp(0.0, 1.0)
        last = (word_valid.sum(1, keepdim=True) - 1).clamp(min=1)  # (R, 1)
        return m, where.float() / last

    def features(self, views: torch.Tensor, visited_index: torch.Tensor, ghost_sources: torch.Tensor,
                 ghost_source_valid: torch.Tensor, m: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
        """Tag features (B, 1 + P + G, 3T) of [STOP, visited, ghosts]; views (U, 12, view_dim),
        m and r (B, T) of each step's instruction."""
        p_views = self.visible(views)  # (U, 12, T)
        p = torch.cat([torch.zeros_like(p_views[:1, 0]).expand(len(visited_index), 1, -1),
                       visited_tokens(p_views)[visited_index],
                       ghost_tokens(p_views, ghost_sources, ghost_source_valid)], dim=1)  # (B, N, T)
        named = p * m[:, None]
        return torch.cat([p, named, named * r[:, None]], dim=-1)

    def forward(self, views, visited_index, ghost_sources, ghost_source_valid, m, r) -> torch.Tensor:
        """What each token gains (B, N, D)."""
        return self.proj(self.features(views, visited_index, ghost_sources, ghost_source_valid, m, r))
