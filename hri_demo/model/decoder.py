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

    def step(self, x, cache: list, memory, memory_mask) -> torch.Tensor:
        """One new position ``x`` (B, 1, d); ``cache`` holds this block's normed inputs of the
        earlier positions (appended to here). Equals :meth:`forward`'s last position in eval."""
        h = self.ln_1(x)  # (B, 1, d)
        cache.append(h)
        keys = torch.cat(cache, dim=1)  # (B, t, d): this and every earlier position
        a, _ = self.attn(h, keys, keys, need_weights=False)  # (B, 1, d)
        x = x + self.drop(a)  # (B, 1, d)
        x = self.cross(x, memory, memory_mask)  # (B, 1, d)
        return x + self.ff(self.ln_2(x))  # (B, 1, d)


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

    def step(self, token, position: int, memory, memory_mask, caches) -> torch.Tensor:
        """Logits (B, V) after feeding ``token`` (B,) at ``position``, reusing ``caches`` (one
        list per block) of the earlier positions: O(T) per token instead of O(T^2). Eval mode."""
        e = self.embed
        x = (e.token(token) * e.scale + e.pe[position])[:, None]  # (B, 1, d)
        for block, cache in zip(self.blocks, caches, strict=True):
            x = block.step(x, cache, memory, memory_mask)  # (B, 1, d)
        return self.head(self.ln_f(x))[:, 0]  # (B, V)

    @torch.no_grad()
    def greedy_decode(
        self, memory, memory_mask, bos_id: int, eos_id: int, max_len: int | None = None
    ) -> torch.Tensor:
        """Greedy tokens (B, T), T <= max_len, without ``<bos>``.

        Each row ends at its first ``<eos>`` (included), and is padded with 0 after it; decoding
        stops when every row has ended or after ``max_len`` tokens (default and maximum:
        ``config.max_output_tokens``). ``<pad>`` and ``<bos>`` are never chosen.
        """
        max_len = self.max_len if max_len is None else max_len
        if max_len > self.max_len:
            raise ValueError(f"max_len {max_len} > max_output_tokens {self.max_len}")
        b = memory.shape[0]
        token = torch.full((b,), bos_id, dtype=torch.long, device=memory.device)  # (B,)
        done = torch.zeros(b, dtype=torch.bool, device=memory.device)  # (B,)
        caches = [[] for _ in self.blocks]
        out = []
        for position in range(max_len):
            logits = self.step(token, position, memory, memory_mask, caches).clone()  # (B, V)
            logits[:, [PAD_ID, bos_id]] = float("-inf")
            token = logits.argmax(dim=-1).masked_fill(done, PAD_ID)  # (B,)
            out.append(token)
            done |= token == eos_id
            if done.all():
                break
        return torch.stack(out, dim=1)  # (B, T)
