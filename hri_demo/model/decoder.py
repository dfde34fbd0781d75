"""Transformer decoder (SPEC §5.5): writes description <sep> intent <sep> suggestion.

Memory is the concatenation of both encoder streams' outputs (:func:`join_memory`) with their
padding masks (True = padding). Each block is pre-norm: causal self-attention, cross-attention over
the memory, feed-forward (:mod:`hri_demo.model.coattention` explains the learned null key/value
that keeps an all-padding memory from giving NaN). Token positions use the sinusoidal encoding
(:class:`hri_demo.model.language.LanguageEmbedding`, ``config.max_output_tokens`` positions); the
output layer shares its weights with the token embedding (as nanoGPT does).

Target self-attention is only causal, without a padding mask: targets are right-padded, so a
real token never sees a padding token; logits at padding positions are meaningless and the loss
ignores them (``ignore_index=0``).
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

from hri_demo.model.coattention import CrossAttention, FeedForward, attention
from hri_demo.model.config import ModelConfig
from hri_demo.model.language import PAD_ID, LanguageEmbedding


def join_memory(
    visual: torch.Tensor, visual_mask: torch.Tensor, language: torch.Tensor, language_mask
) -> tuple[torch.Tensor, torch.Tensor]:
    """Both streams as one memory (B, V + L, d) with its padding mask (B, V + L)."""
    return torch.cat([visual, language], dim=1), torch.cat([visual_mask, language_mask], dim=1)


def causal_mask(t: int, device=None) -> torch.Tensor:
    """(t, t) bool, True where attention is not allowed (a later position)."""
    return torch.ones(t, t, dtype=torch.bool, device=device).triu(diagonal=1)


class DecoderBlock(nn.Module):
    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.ln_1 = nn.LayerNorm(config.d_model)
        self.attn = attention(config)
        self.drop = nn.Dropout(config.dropout)
        self.cross = CrossAttention(config)
        self.ln_2 = nn.LayerNorm(config.d_model)
        self.ff = FeedForward(config)

    def forward(self, x, memory, memory_mask) -> torch.Tensor:
        h = self.ln_1(x)  # (B, T, d)
        mask = causal_mask(x.shape[1], x.device)  # (T, T)
        a, _ = self.attn(h, h, h, attn_mask=mask, need_weights=False)  # (B, T, d)
        x = x + self.drop(a)  # (B, T, d)
        x = self.cross(x, memory, memory_mask)  # (B, T, d)
        return x + self.ff(self.ln_2(x))  # (B, T, d)

    def start(self, memory, memory_mask) -> dict:
        """Incremental-decoding state: the cross-attention keys/values of the memory, computed
        once, and the self-attention keys/values so far (only the learned null at first)."""
        b, d = memory.shape[0], memory.shape[2]
        cross = self.cross.attn
        w, bias = cross.in_proj_weight, cross.in_proj_bias
        kv = self.cross.ln_kv(memory)  # (B, S, d)
        k = torch.cat(
            [F.linear(kv, w[d : 2 * d], bias[d : 2 * d]), cross.bias_k.expand(b, 1, d)], 1
        )
        v = torch.cat([F.linear(kv, w[2 * d :], bias[2 * d :]), cross.bias_v.expand(b, 1, d)], 1)
        keep = torch.cat([~memory_mask, memory_mask.new_ones(b, 1)], 1)  # (B, S + 1)
        n = cross.num_heads
        return {
            "cross_k": _heads(k, n),  # (B, n, S + 1, d / n)
            "cross_v": _heads(v, n),
            "cross_keep": keep[:, None, None, :],  # (B, 1, 1, S + 1)
            "self_k": _heads(self.attn.bias_k.expand(b, 1, d), n),  # (B, n, 1, d / n)
            "self_v": _heads(self.attn.bias_v.expand(b, 1, d), n),
        }

    def step(self, x, state: dict) -> torch.Tensor:
        """One new position ``x`` (B, 1, d) given :meth:`start`'s ``state`` (updated here).
        Equals :meth:`forward`'s last position in eval mode, with one projection per token."""
        n, d = self.attn.num_heads, x.shape[-1]
        q, k, v = F.linear(self.ln_1(x), self.attn.in_proj_weight, self.attn.in_proj_bias).chunk(
            3, dim=-1
        )  # 3 x (B, 1, d)
        state["self_k"] = torch.cat([state["self_k"], _heads(k, n)], 2)  # (B, n, t + 1, d / n)
        state["self_v"] = torch.cat([state["self_v"], _heads(v, n)], 2)
        a = F.scaled_dot_product_attention(_heads(q, n), state["self_k"], state["self_v"])
        x = x + self.attn.out_proj(_merge(a))  # (B, 1, d)
        cross = self.cross.attn
        q = F.linear(self.cross.ln_q(x), cross.in_proj_weight[:d], cross.in_proj_bias[:d])
        a = F.scaled_dot_product_attention(
            _heads(q, n), state["cross_k"], state["cross_v"], attn_mask=state["cross_keep"]
        )  # (B, n, 1, d / n)
        x = x + cross.out_proj(_merge(a))  # (B, 1, d)
        return x + self.ff(self.ln_2(x))  # (B, 1, d)


def _heads(x: torch.Tensor, n: int) -> torch.Tensor:
    """(B, T, d) -> (B, n, T, d / n)."""
    b, t, d = x.shape
    return x.view(b, t, n, d // n).transpose(1, 2)


def _merge(x: torch.Tensor) -> torch.Tensor:
    """(B, n, T, d / n) -> (B, T, d)."""
    b, n, t, dh = x.shape
    return x.transpose(1, 2).reshape(b, t, n * dh)


class Decoder(nn.Module):
    """tokens (B, T) + memory (B, S, d) + memory_mask (B, S) -> logits (B, T, vocab_size)."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.max_len = config.max_output_tokens
        self.embed = LanguageEmbedding(config, max_len=self.max_len)
        self.blocks = nn.ModuleList(DecoderBlock(config) for _ in range(config.decoder_layers))
        self.ln_f = nn.LayerNorm(config.d_model)
        self.head = nn.Linear(config.d_model, config.vocab_size, bias=False)
        self.head.weight = self.embed.token.weight  # weight tying

    def forward(self, tokens, memory, memory_mask) -> torch.Tensor:
        x, _ = self.embed(tokens)  # (B, T, d)
        for block in self.blocks:
            x = block(x, memory, memory_mask)  # (B, T, d)
        return self.head(self.ln_f(x))  # (B, T, V)

    def start(self, memory, memory_mask) -> list[dict]:
        """Per block the incremental state for :meth:`step` (memory keys/values computed once)."""
        return [block.start(memory, memory_mask) for block in self.blocks]

    def step(self, token, position: int, states: list[dict]) -> torch.Tensor:
        """Logits (B, V) after feeding ``token`` (B,) at ``position``; ``states`` from
        :meth:`start` hold the earlier positions: O(T) per token instead of O(T^2). Eval mode."""
        e = self.embed
        x = (e.token(token) * e.scale + e.pe[position])[:, None]  # (B, 1, d)
        for block, state in zip(self.blocks, states, strict=True):
            x = block.step(x, state)  # (B, 1, d)
        return self.head(self.ln_f(x))[:, 0]  # (B, V)

    @torch.no_grad()
    def greedy_decode(
        self,
        memory,
        memory_mask,
        bos_id: int,
        eos_id: int,
        max_len: int | None = None,
        adjust=None,
    ) -> torch.Tensor:
        """Greedy tokens (B, T), T <= max_len, without ``<bos>``.

        Each row ends at its first ``<eos>`` (included), and is padded with 0 after it; decoding
        stops when every row has ended or after ``max_len`` tokens (default and maximum:
        ``config.max_output_tokens``). ``<pad>`` and ``<bos>`` are never chosen. ``adjust``, if
        given, is called as ``adjust(logits (B, V), previous tokens (B,))`` before each choice
        (``<bos>`` first) and may change the logits in place: a decision rule on top of the
        model, such as a bias on one choice.
        """
        max_len = self.max_len if max_len is None else max_len
        if max_len > self.max_len:
            raise ValueError(f"max_len {max_len} > max_output_tokens {self.max_len}")
        b = memory.shape[0]
        token = torch.full((b,), bos_id, dtype=torch.long, device=memory.device)  # (B,)
        done = torch.zeros(b, dtype=torch.bool, device=memory.device)  # (B,)
        states = self.start(memory, memory_mask)
        out = []
        for position in range(max_len):
            logits = self.step(token, position, states).clone()  # (B, V)
            logits[:, [PAD_ID, bos_id]] = float("-inf")
            if adjust is not None:
                adjust(logits, token)
            token = logits.argmax(dim=-1).masked_fill(done, PAD_ID)  # (B,)
            out.append(token)
            done |= token == eos_id
            if done.all():
                break
        return torch.stack(out, dim=1)  # (B, T)
