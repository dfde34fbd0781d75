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

    def extend(self, x, state: dict) -> torch.Tensor:
        """New positions ``x`` (B, T, d) after those in :meth:`start`'s ``state`` (updated
        here). Equals :meth:`forward` at those positions in eval mode, one projection per token."""
        n, d, t = self.attn.num_heads, x.shape[-1], x.shape[1]
        q, k, v = F.linear(self.ln_1(x), self.attn.in_proj_weight, self.attn.in_proj_bias).chunk(
            3, dim=-1
        )  # 3 x (B, T, d)
        state["self_k"] = torch.cat([state["self_k"], _heads(k, n)], 2)  # (B, n, S, d / n)
        state["self_v"] = torch.cat([state["self_v"], _heads(v, n)], 2)
        allowed = None  # one new position sees every key
        if t > 1:  # new positions see the earlier ones and the null, not each other's future
            keys = state["self_k"].shape[2]
            allowed = ~causal_mask(t, x.device)  # (T, T)
            allowed = torch.cat([allowed.new_ones(t, keys - t), allowed], 1)  # (T, S)
        a = F.scaled_dot_product_attention(
            _heads(q, n), state["self_k"], state["self_v"], attn_mask=allowed
        )  # (B, n, T, d / n)
        x = x + self.attn.out_proj(_merge(a))  # (B, T, d)
        cross = self.cross.attn
        q = F.linear(self.cross.ln_q(x), cross.in_proj_weight[:d], cross.in_proj_bias[:d])
        a = F.scaled_dot_product_attention(
            _heads(q, n), state["cross_k"], state["cross_v"], attn_mask=state["cross_keep"]
        )  # (B, n, T, d / n)
        x = x + cross.out_proj(_merge(a))  # (B, T, d)
        return x + self.ff(self.ln_2(x))  # (B, T, d)

    @staticmethod
    def truncate(state: dict, positions: int) -> None:
        """Keep the null and the first ``positions`` positions' self keys/values."""
        state["self_k"] = state["self_k"][:, :, : 1 + positions]
        state["self_v"] = state["self_v"][:, :, : 1 + positions]


def _heads(x: torch.Tensor, n: int) -> torch.Tensor:
    """(B, T, d) -> (B, n, T, d / n)."""
    b, t, d = x.shape
    return x.view(b, t, n, d // n).transpose(1, 2)


def _choose(logits: torch.Tensor, bos_id: int) -> torch.Tensor:
    """Greedy token ids (B,) from logits (B, V); ``<pad>`` and ``<bos>`` are never chosen."""
    logits = logits.clone()
    logits[:, [PAD_ID, bos_id]] = float("-inf")
    return logits.argmax(dim=-1)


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

    def extend(self, tokens, position: int, states: list[dict]) -> torch.Tensor:
        """Logits (B, T, V) after feeding ``tokens`` (B, T) from ``position`` on; ``states`` from
        :meth:`start` hold the earlier positions: O(T) per token instead of O(T^2). Eval mode."""
        e = self.embed
        x = e.token(tokens) * e.scale + e.pe[position : position + tokens.shape[1]]  # (B, T, d)
        for block, state in zip(self.blocks, states, strict=True):
            x = block.extend(x, state)  # (B, T, d)
        return self.head(self.ln_f(x))  # (B, T, V)

    def step(self, token, position: int, states: list[dict]) -> torch.Tensor:
        """Logits (B, V) after feeding ``token`` (B,) at ``position`` (see :meth:`extend`)."""
        return self.extend(token[:, None], position, states)[:, 0]  # (B, V)

    def truncate(self, states: list[dict], positions: int) -> None:
        """Keep the first ``positions`` positions of every block's incremental state."""
        for block, state in zip(self.blocks, states, strict=True):
            block.truncate(state, positions)

    @torch.no_grad()
    def greedy_decode(
        self,
        memory,
        memory_mask,
        bos_id: int,
        eos_id: int,
        max_len: int | None = None,
        draft: list[int] | None = None,
    ) -> torch.Tensor:
        """Greedy tokens (B, T) of this decoder alone: :func:`greedy_decode` with one member."""
        return greedy_decode([self], [memory], [memory_mask], bos_id, eos_id, max_len, draft)


def _next_scores(decoders, tokens, position: int, states) -> torch.Tensor:
    """Scores (B, T, V) of the next token after ``tokens`` (B, T) fed from ``position``: one
    decoder's logits, or several decoders' mean log-probabilities (an ensemble)."""
    if tokens.shape[1] == 1:  # one step (Decoder.step)
        feed = lambda d, s: d.step(tokens[:, 0], position, s)[:, None]  # noqa: E731
    else:
        feed = lambda d, s: d.extend(tokens, position, s)  # noqa: E731
    if len(decoders) == 1:
        return feed(decoders[0], states[0])  # (B, T, V)
    pairs = zip(decoders, states, strict=True)
    return torch.stack([feed(d, s).log_softmax(-1) for d, s in pairs]).mean(0)  # (B, T, V)


def _accept(decoders, fed: list[int], position: int, guess: list[int], bos_id, eos_id, states):
    """Feed ``fed`` (its last token the last one chosen) from ``position`` with ``guess``
    after it, in one parallel pass; returns the greedy tokens that agree with ``guess`` and then
    the first greedy token where they differ (or the one after the guess). ``states`` are left
    holding exactly the positions of the tokens those choices read."""
    tokens = torch.tensor([[*fed, *guess]])  # (1, T)
    scores = _next_scores(decoders, tokens, position, states)[0, len(fed) - 1 :]  # (k, V)
    out = []
    for t in range(len(scores)):
        out.append(int(_choose(scores[t : t + 1], bos_id)))
        if t >= len(guess) or out[-1] != guess[t] or out[-1] == eos_id:
            break
    for decoder, state in zip(decoders, states, strict=True):
        decoder.truncate(state, position + len(fed) - 1 + len(out))
    return out


def _guess(draft: list[int], out: list[int], chunk: int) -> list[int]:
    """Where the output so far meets the draft again: the ``chunk`` draft tokens after the last
    place where the draft holds the output's last two tokens, else its last token (none when it
    holds neither). A wrong guess costs only that pass's extra width: a pass always yields the
    next greedy token."""
    for n in (2, 1):
        if len(out) < n:
            continue
        last = tuple(out[-n:])
        for j in range(len(draft) - n, -1, -1):
            if tuple(draft[j : j + n]) == last:
                return draft[j + n : j + n + chunk]
    return []


def _drafted(decoders, draft: list[int], bos_id: int, eos_id: int, states, max_len: int):
    """Greedy decoding of one row from ``draft`` (see :func:`greedy_decode`): (1, T)."""
    out = _accept(decoders, [bos_id], 0, draft[: max_len - 1], bos_id, eos_id, states)
    while out[-1] != eos_id and len(out) < max_len:
        guess = _guess(draft, out, DRAFT_CHUNK)[: max_len - len(out) - 1]
        out += _accept(decoders, [out[-1]], len(out), guess, bos_id, eos_id, states)
    return torch.tensor([out])  # (1, T)


DRAFT_CHUNK = 8  # draft tokens checked in one pass after the output meets the draft again


@torch.no_grad()
def greedy_decode(
    decoders: list[Decoder],
    memories: list[torch.Tensor],
    memory_masks: list[torch.Tensor],
    bos_id: int,
    eos_id: int,
    max_len: int | None = None,
    draft: list[int] | None = None,
) -> torch.Tensor:
    """Greedy tokens (B, T), T <= max_len, without ``<bos>``, of one decoder or an ensemble.

    ``decoders[i]`` reads ``memories[i]`` (B, S_i, d) with ``memory_masks[i]`` (B, S_i); with
    several, each token is the one of highest mean log-probability over the members (same
    vocabulary). Each row ends at its first ``<eos>`` (included), and is padded with 0 after
    it; decoding stops when every row has ended or after ``max_len`` tokens (default and
    maximum: the smallest ``config.max_output_tokens``). ``<pad>`` and ``<bos>`` are never
    chosen.

    ``draft`` (one row only): a guess of the output, e.g. the previous frame's. Its tokens are
    checked in one parallel pass and kept as long as they are what greedy decoding would
    choose; from the first difference decoding goes on token by token, and wherever its last two
    tokens appear in the draft again, the draft's next tokens are checked in one pass the same
    way (a description that gained or lost a phrase is mostly the old one). The result is greedy
    decoding's (up to float rounding), in far fewer steps when the guess is close.
    """
    limit = min(d.max_len for d in decoders)
    max_len = limit if max_len is None else max_len
    if max_len > limit:
        raise ValueError(f"max_len {max_len} > max_output_tokens {limit}")
    memory = memories[0]
    b = memory.shape[0]
    states = [d.start(m, k) for d, m, k in zip(decoders, memories, memory_masks, strict=True)]
    if draft and b == 1:
        return _drafted(decoders, list(draft), bos_id, eos_id, states, max_len)
    token = torch.full((b,), bos_id, dtype=torch.long, device=memory.device)  # (B,)
    done = torch.zeros(b, dtype=torch.bool, device=memory.device)  # (B,)
    out = []
    for position in range(max_len):
        scores = _next_scores(decoders, token[:, None], position, states)[:, 0]  # (B, V)
        token = _choose(scores, bos_id).masked_fill(done, PAD_ID)  # (B,)
        out.append(token)
        done |= token == eos_id
        if done.all():
            break
    return torch.stack(out, dim=1)  # (B, T)
