"""ViLBERT-style co-attentional encoder (SPEC §5.4): a visual and a language stream.

Visual stream: region tokens (plus the R_emb token of :mod:`hri_demo.model.relation` when
``config.use_graph``; the caller concatenates it). Language stream: the word tokens of
:mod:`hri_demo.model.language`. Each stream first runs its own self-attention layers
(``visual_layers``, ``language_layers`` deep), then ``coattention_layers`` co-attention blocks.
In a block, each stream's queries attend to the *other* stream's keys and values (both directions
read the states from before the block, as in ViLBERT), then each stream runs its own
self-attention and feed-forward layer.

Layers are **pre-norm**: ``x = x + Dropout(Sublayer(LayerNorm(x)))``, which trains more stably
from scratch than post-norm; each stream ends with a LayerNorm.

Padding. Both masks are True at padding and are passed as ``key_padding_mask``, so padding never
feeds any other position. A stream may be all padding (no words said yet, nothing detected with
``use_graph=False``): every attention has a learned null key/value (``add_bias_kv=True``) that no
mask hides, so a query always has something to attend to (no NaN) and a query facing an
all-padding stream reads only the null. Outputs at padding positions are set to 0.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from hri_demo.model.config import ModelConfig


def attention(config: ModelConfig) -> nn.MultiheadAttention:
    """Multi-head attention with a learned null key/value (see the module docstring)."""
    return nn.MultiheadAttention(
        config.d_model, config.n_heads, dropout=config.dropout, batch_first=True, add_bias_kv=True
    )


class FeedForward(nn.Module):
    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        d, h = config.d_model, config.ff_mult * config.d_model
        self.net = nn.Sequential(
            nn.Linear(d, h), nn.GELU(), nn.Linear(h, d), nn.Dropout(config.dropout)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)  # (B, T, d)


class SelfBlock(nn.Module):
    """Pre-norm self-attention + feed-forward over one stream."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.ln_1 = nn.LayerNorm(config.d_model)
        self.attn = attention(config)
        self.drop = nn.Dropout(config.dropout)
        self.ln_2 = nn.LayerNorm(config.d_model)
        self.ff = FeedForward(config)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        h = self.ln_1(x)  # (B, T, d)
        a, _ = self.attn(h, h, h, key_padding_mask=mask, need_weights=False)  # (B, T, d)
        x = x + self.drop(a)  # (B, T, d)
        return x + self.ff(self.ln_2(x))  # (B, T, d)


class CrossAttention(nn.Module):
    """Pre-norm residual attention of one stream's queries over another stream's keys/values."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.ln_q = nn.LayerNorm(config.d_model)
        self.ln_kv = nn.LayerNorm(config.d_model)
        self.attn = attention(config)
        self.drop = nn.Dropout(config.dropout)
        self.keep_weights = False  # True: keep the last call's weights in ``weights``
        self.weights: torch.Tensor | None = None  # (B, T, S + 1), heads averaged; the null last

    def forward(self, x: torch.Tensor, other: torch.Tensor, other_mask: torch.Tensor):
        q, kv = self.ln_q(x), self.ln_kv(other)  # (B, T, d), (B, S, d)
        keep = self.keep_weights
        a, w = self.attn(q, kv, kv, key_padding_mask=other_mask, need_weights=keep)  # (B, T, d)
        self.weights = w if keep else None  # (B, T, S + 1)
        return x + self.drop(a)  # (B, T, d)


class CoattentionBlock(nn.Module):
    """Cross-attention both ways, then each stream's own self-attention and feed-forward."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.cross_v = CrossAttention(config)  # visual queries, language keys/values
        self.cross_l = CrossAttention(config)  # language queries, visual keys/values
        self.self_v = SelfBlock(config)
        self.self_l = SelfBlock(config)

    def forward(self, vis, vis_mask, lang, lang_mask) -> tuple[torch.Tensor, torch.Tensor]:
        vis, lang = self.cross_v(vis, lang, lang_mask), self.cross_l(lang, vis, vis_mask)
        return self.self_v(vis, vis_mask), self.self_l(lang, lang_mask)  # (B, V, d), (B, L, d)


class CoattentionEncoder(nn.Module):
    """(visual (B, V, d), mask, language (B, L, d), mask) -> (visual_out, language_out)."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.visual = nn.ModuleList(SelfBlock(config) for _ in range(config.visual_layers))
        self.language = nn.ModuleList(SelfBlock(config) for _ in range(config.language_layers))
        self.blocks = nn.ModuleList(
            CoattentionBlock(config) for _ in range(config.coattention_layers)
        )
        self.ln_v = nn.LayerNorm(config.d_model)
        self.ln_l = nn.LayerNorm(config.d_model)

    def forward(
        self,
        visual: torch.Tensor,
        visual_mask: torch.Tensor,
        language: torch.Tensor,
        language_mask: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        vis, lang = visual, language  # (B, V, d), (B, L, d)
        for block in self.visual:
            vis = block(vis, visual_mask)  # (B, V, d)
        for block in self.language:
            lang = block(lang, language_mask)  # (B, L, d)
        for block in self.blocks:
            vis, lang = block(vis, visual_mask, lang, language_mask)  # (B, V, d), (B, L, d)
        vis = self.ln_v(vis).masked_fill(visual_mask[..., None], 0.0)  # (B, V, d)
        lang = self.ln_l(lang).masked_fill(language_mask[..., None], 0.0)  # (B, L, d)
        return vis, lang
