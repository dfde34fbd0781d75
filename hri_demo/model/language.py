"""Word tokens -> language stream input (SPEC §5.3): embedding + sinusoidal positions + dropout.

The positional encoding is the fixed one of Vaswani et al. (2017, §3.5)::

    PE[pos, 2i]     = sin(pos / 10000^(2i / d))
    PE[pos, 2i + 1] = cos(pos / 10000^(2i / d))

added to the token embedding, which is multiplied by sqrt(d_model) as in that paper. Token id 0 is
``<pad>`` (``hri_demo.data.dataset.SPECIALS``); the returned mask is True at padding.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn

from hri_demo.model.config import ModelConfig

PAD_ID = 0


def sinusoidal_encoding(length: int, d: int) -> torch.Tensor:
    """(length, d) float32 table of the sinusoidal positional encoding (``d`` even or odd)."""
    pos = torch.arange(length, dtype=torch.float64)[:, None]  # (length, 1)
    i2 = torch.arange(0, d, 2, dtype=torch.float64)  # (ceil(d / 2),) the 2i of each pair
    angle = pos / torch.pow(10000.0, i2 / d)  # (length, ceil(d / 2))
    pe = torch.zeros(length, d, dtype=torch.float64)  # (length, d)
    pe[:, 0::2] = torch.sin(angle)
    pe[:, 1::2] = torch.cos(angle[:, : d // 2])
    return pe.float()


class LanguageEmbedding(nn.Module):
    """Tokens (B, T) -> embeddings (B, T, d_model) and padding mask (B, T), True = padding."""

    def __init__(self, config: ModelConfig, max_len: int | None = None) -> None:
        super().__init__()
        self.max_len = max_len or config.max_utterance_tokens
        self.scale = math.sqrt(config.d_model)
        self.token = nn.Embedding(config.vocab_size, config.d_model)
        # std d^-1/2: after the sqrt(d) scale a token's embedding has unit-variance entries, and
        # a head tied to these weights starts with logits of about unit scale (N(0, 1) weights
        # would start the decoder's cross-entropy near 30 instead of near ln(vocab_size)).
        nn.init.normal_(self.token.weight, std=config.d_model**-0.5)
        self.register_buffer(
            "pe", sinusoidal_encoding(self.max_len, config.d_model), persistent=False
        )
        self.drop = nn.Dropout(config.dropout)

    def forward(self, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        t = tokens.shape[1]
        if t > self.max_len:
            raise ValueError(f"{t} tokens, at most {self.max_len} positions")
        x = self.token(tokens) * self.scale + self.pe[:t]  # (B, T, d_model)
        return self.drop(x), tokens == PAD_ID  # (B, T, d_model), (B, T)
