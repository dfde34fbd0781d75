"""The one configuration of ViLing-MMT (nanoGPT style): every module takes it; checkpoints carry it.

Sizes are small by default so that training fits 2 CPU cores (SPEC §8); ``tiny()`` is for tests.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass(frozen=True)
class ModelConfig:
    # --- vision ---------------------------------------------------------------------------------
    image_size: int = 128  # input images are resized to image_size x image_size (px)
    width: float = 0.25  # Darknet-53 width multiplier (1.0: 32..1024 channels)
    num_classes: int = 19  # detector classes (catalogue objects + person)
    anchors: tuple[tuple[float, float], ...] = (  # 9 (w, h) in px, 3 per stride 8, 16, 32
        (4, 4),
        (8, 8),
        (12, 12),
        (16, 16),
        (24, 24),
        (32, 32),
        (48, 48),
        (64, 64),
        (96, 96),
    )
    max_regions: int = 12  # visual tokens per frame (highest-scoring detections after NMS)
    score_threshold: float = 0.3  # detections kept as regions
    nms_iou: float = 0.45
    roi_size: int = 4  # RoIAlign output size (roi_size x roi_size) before global average pooling
    # --- shared width ---------------------------------------------------------------------------
    d_model: int = 128  # width of both streams and the decoder
    region_dim: int = 512  # region features are projected to this, then to d_model (SPEC §5.1)
    n_heads: int = 4
    dropout: float = 0.1
    # --- language and decoder -------------------------------------------------------------------
    vocab_size: int = 1000
    max_utterance_tokens: int = 64  # the most recent tokens of the words said so far
    max_output_tokens: int = 96  # description + intent + suggestion
    # --- relation encoder ----------------------------------------------------------------------
    use_graph: bool = True  # False: the ViLing-MMT-G ablation (no R_emb)
    # --- the robot's own state -----------------------------------------------------------------
    # a visual-stream token saying whether the robot is carrying out a move (what it knows of
    # itself; the camera often cannot tell an arm that just set off from an idle one)
    robot_state: bool = False
    # with robot_state: the object of the move the robot is carrying out, added to that token (the
    # policy started the move, so it knows; the camera often cannot see what is in the gripper)
    robot_object: bool = False
    # --- what changed since the previous frame ---------------------------------------------------
    # each region token also reads how its box moved since the previous decision's frame (the
    # nearest box of its class there; none: new): a single frame often cannot tell reaching from
    # carrying, or an idle person from one setting off (regions.motion_features)
    motion: bool = False
    # --- encoder depths (ViLBERT-style co-attention) -------------------------------------------
    visual_layers: int = 1  # self-attention layers of the visual stream before co-attention
    language_layers: int = 2  # self-attention layers of the language stream before co-attention
    coattention_layers: int = 2  # co-attention blocks (each: cross, self, feed-forward per stream)
    decoder_layers: int = 2
    ff_mult: int = 4
    extra: dict = field(default_factory=dict, compare=False)  # free-form notes

    def to_dict(self) -> dict:
        d = asdict(self)
        d["anchors"] = [list(a) for a in self.anchors]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ModelConfig:
        d = dict(d)
        d["anchors"] = tuple(tuple(a) for a in d["anchors"])
        return cls(**d)

    @classmethod
    def tiny(cls, **kw) -> ModelConfig:
        """A model small enough to train in seconds (tests)."""
        base = dict(
            image_size=64,
            width=0.0625,
            d_model=32,
            region_dim=64,
            n_heads=2,
            visual_layers=1,
            language_layers=1,
            coattention_layers=1,
            decoder_layers=1,
            max_regions=6,
            max_output_tokens=48,
        )
        return cls(**{**base, **kw})
