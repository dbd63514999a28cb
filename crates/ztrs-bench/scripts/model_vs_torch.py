"""The ZTRS scorer of ztrs-model (crates/ztrs-model/src/net.rs, loss.rs) written again in PyTorch.

Run through model_vs_torch.sh (which makes the venv), normally by `cargo xtask bench model --torch`.

The network is ztrs_model::Model, parameter for parameter (the names are those of our safetensors
checkpoints, so `load_state_dict` takes one as it is): the ResNet-style backbone to image tokens with a
positional embedding, the trajectory tokenizer (280 features -> MLP) and its post-norm self-attention
encoder at batch 1, the post-norm decoder (optional self-attention, cross-attention to the image tokens,
FFN), the ego status added to every token, the policy head and the 8 fused scoring heads. The loss is
ztrs_model::loss::ztrs_loss: the clamped per-sample advantage with the unbiased std, the policy term on
softmax probabilities, and the weighted BCE of the 8 heads with NC and DDC thresholded at 0.75.

Two modes:
- timing (default): batch 16 at the config's N (the first N rows of --vocab), seeded random frames,
  the targets of the Rust bench (sub-scores all 1, psi = arange(B*N) / (B*N)). One step is the forward of
  the previous frames under no_grad, the forward of the current frames, the loss, backward and an Adam
  step (lr 2e-4), as `cargo xtask bench model` times candle's; one warm-up, then the best of --repeats.
  Prints `torch_train_step_ms_b16: Z (forwards ... ms, backward ... ms, Adam ... ms)`.
- check (--check DIR): DIR holds model.safetensors (a checkpoint written by Model::save) and
  inputs.safetensors (written by the xtask: image, status, sub_scores, psi, the (N, 280) vocabulary
  features, and candle's policy, scores, loss and gradients for them). The forward uses the stored
  features (exact); the features are also recomputed here from the checkpoint's vocabulary and compared.
  Prints the largest differences between torch and candle.
"""

import argparse
import math
import time
import tomllib

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

SCORE_HEADS = ["nc", "dac", "ttc", "ep", "ddc", "lk", "tlc", "hc"]
HEAD_WEIGHTS = [3.0, 3.0, 4.0, 2.0, 1.0, 2.0, 3.0, 1.0]
ADVANTAGE_CLAMP = 3.0
ADVANTAGE_EPS = 1e-7
STATUS_DIM = 8
FEATURES = 280
LN_EPS = 1e-5
# The tokenizer's normalisation constants (crates/ztrs-model/src/tokenizer.rs), as f32.
DX_MEAN = np.float32(2.950225591659546)
DX_RANGE = np.float32(4.52533745657686)
DY_MEAN = np.float32(0.0607292577624321)
DY_RANGE = np.float32(5.0728104040026665)


def vocabulary_features(vocabulary: np.ndarray) -> np.ndarray:
    """The (N, 280) tokenizer input of an (N, 40, 3) vocabulary: per pose x, y, heading, the normalised
    step dx and dy (from the origin for the first pose), sin and cos of the heading; time-major, f32."""
    v = vocabulary.astype(np.float32)
    x, y, h = v[..., 0], v[..., 1], v[..., 2]
    zero = np.zeros_like(x[:, :1])
    dx = x - np.concatenate([zero, x[:, :-1]], axis=1)
    dy = y - np.concatenate([zero, y[:, :-1]], axis=1)
    f = np.stack(
        [x, y, h, (dx - DX_MEAN) / DX_RANGE, (dy - DY_MEAN) / DY_RANGE, np.sin(h), np.cos(h)], axis=-1
    )
    return f.reshape(v.shape[0], FEATURES).astype(np.float32)


class Attention(nn.Module):
    """Multi-head attention with separate q / k / v / out projections (named as ours)."""

    def __init__(self, d: int, heads: int, bias: bool):
        super().__init__()
        self.heads = heads
        self.q = nn.Linear(d, d, bias=bias)
        self.k = nn.Linear(d, d, bias=bias)
        self.v = nn.Linear(d, d, bias=bias)
        self.o = nn.Linear(d, d, bias=bias)

    def forward(self, x: torch.Tensor, memory: torch.Tensor, mask=None) -> torch.Tensor:
        b, lq, d = x.shape
        lk = memory.shape[1]
        hd = d // self.heads

        def split(t: torch.Tensor, length: int) -> torch.Tensor:
            return t.reshape(t.shape[0], length, self.heads, hd).transpose(1, 2)

        q = split(self.q(x), lq)
        k = split(self.k(memory), lk)
        v = split(self.v(memory), lk)
        # softmax(q k^T / sqrt(hd)) v, no dropout; `mask` (B, Lk), True where a key is real.
        attn_mask = None if mask is None else mask[:, None, None, :]
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=attn_mask)
        return self.o(out.transpose(1, 2).reshape(b, lq, d))


class FeedForward(nn.Module):
    def __init__(self, d: int, hidden: int):
        super().__init__()
        self.up = nn.Linear(d, hidden)
        self.down = nn.Linear(hidden, d)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.down(F.relu(self.up(x)))


def layer_norm(width: int) -> nn.LayerNorm:
    return nn.LayerNorm(width, eps=LN_EPS)


class EncoderLayer(nn.Module):
    """Post-norm self-attention layer; the attention has no biases."""

    def __init__(self, d: int, heads: int, ffn: int):
        super().__init__()
        self.attention = Attention(d, heads, bias=False)
        self.ln1 = layer_norm(d)
        self.ffn = FeedForward(d, ffn)
        self.ln3 = layer_norm(d)

    def forward(self, x: torch.Tensor, mask=None) -> torch.Tensor:
        x = self.ln1(x + self.attention(x, x, mask))
        return self.ln3(x + self.ffn(x))


class DecoderLayer(nn.Module):
    """Post-norm decoder layer as PyTorch's TransformerDecoderLayer (self-attention optional)."""

    def __init__(self, d: int, heads: int, ffn: int, self_attention: bool):
        super().__init__()
        if self_attention:
            self.self_attention = Attention(d, heads, bias=True)
            self.ln1 = layer_norm(d)
        else:
            self.self_attention = None
        self.cross_attention = Attention(d, heads, bias=True)
        self.ln2 = layer_norm(d)
        self.ffn = FeedForward(d, ffn)
        self.ln3 = layer_norm(d)

    def forward(self, x: torch.Tensor, memory: torch.Tensor, mask=None) -> torch.Tensor:
        if self.self_attention is not None:
            x = self.ln1(x + self.self_attention(x, x))
        x = self.ln2(x + self.cross_attention(x, memory, mask))
        return self.ln3(x + self.ffn(x))


def scene_features(s: dict) -> int:
    """ztrs_model::scene_tokens::SceneLayout::features."""
    return 5 + max(16, 2 * s["chunk_points"] + 7)


class SceneEncoder(nn.Module):
    """The `scene` input's encoder: rows (B, 1, K + M, features + 1) whose last column flags the real
    tokens (first), the ego status as a token in front, post-norm self-attention with the padding
    masked."""

    def __init__(self, c: dict):
        super().__init__()
        d, s = c["d_model"], c["scene"]
        self.features = scene_features(s)
        self.embed = nn.ModuleList([nn.Linear(self.features, d), nn.Linear(d, d)])
        self.ego = nn.Linear(STATUS_DIM, d)
        self.layers = s["encoder_layers"]
        for i in range(self.layers):
            self.add_module(f"encoder{i}", EncoderLayer(d, c["heads"], c["ffn_dim"]))

    def forward(self, rows: torch.Tensor, status: torch.Tensor):
        b = rows.shape[0]
        rows = rows.reshape(b, -1, self.features + 1)
        valid = 1 + (rows[..., -1] == 1.0).to(torch.int64).sum(dim=1)
        e0, e1 = self.embed
        tokens = e1(F.relu(e0(rows[..., : self.features])))
        x = torch.cat([self.ego(status).unsqueeze(1), tokens], dim=1)
        mask = torch.arange(x.shape[1])[None, :] < valid[:, None]
        for i in range(self.layers):
            x = getattr(self, f"encoder{i}")(x, mask)
        return x, mask


class Block(nn.Module):
    """Residual block: conv3x3 (stride), ReLU, conv3x3, plus the (projected) shortcut, ReLU."""

    def __init__(self, cin: int, cout: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride=stride, padding=1)
        self.conv2 = nn.Conv2d(cout, cout, 3, stride=1, padding=1)
        if stride != 1 or cin != cout:
            self.shortcut = nn.Conv2d(cin, cout, 1, stride=stride, padding=0)
        else:
            self.shortcut = None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv2(F.relu(self.conv1(x)))
        s = x if self.shortcut is None else self.shortcut(x)
        return F.relu(y + s)


class Stage(nn.Module):
    def __init__(self, blocks: list):
        super().__init__()
        for k, block in enumerate(blocks):
            self.add_module(f"block{k}", block)
        self.count = len(blocks)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for k in range(self.count):
            x = getattr(self, f"block{k}")(x)
        return x


class Backbone(nn.Module):
    def __init__(self, c: dict):
        super().__init__()
        b = c["backbone"]
        inp = c["input"]
        d = c["d_model"]
        self.stem = nn.Conv2d(inp["channels"], b["stem_channels"], 3, stride=2, padding=1)
        channels = b["stem_channels"]
        self.stages = len(b["stage_channels"])
        for s, (out, n) in enumerate(zip(b["stage_channels"], b["blocks_per_stage"])):
            blocks = []
            for k in range(n):
                stride = 2 if s > 0 and k == 0 else 1
                blocks.append(Block(channels, out, stride))
                channels = out
            self.add_module(f"stage{s}", Stage(blocks))
        stride = 2 << max(len(b["stage_channels"]) - 1, 0)
        rows = -(-inp["height"] // stride)
        cols = -(-inp["width"] // stride)
        self.pool = (rows // b["token_rows"], cols // b["token_cols"])
        self.project = nn.Conv2d(channels, d, 1)
        self.position = nn.Embedding(b["token_rows"] * b["token_cols"], d)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        x = F.relu(self.stem(image))
        for s in range(self.stages):
            x = getattr(self, f"stage{s}")(x)
        x = self.project(F.avg_pool2d(x, self.pool))
        # (B, d, rows, cols) -> (B, rows * cols, d), plus the positional embedding.
        return x.flatten(2).transpose(1, 2) + self.position.weight


class Tokenizer(nn.Module):
    def __init__(self, hidden: int, d: int):
        super().__init__()
        self.up = nn.Linear(FEATURES, hidden)
        self.down = nn.Linear(hidden, d)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.down(F.relu(self.up(features)))


class ScoreOut(nn.Module):
    """The 8 heads' h -> 1 output layers as one (8, h) weight and (8,) bias."""

    def __init__(self, heads: int, hidden: int):
        super().__init__()
        bound = 1.0 / math.sqrt(hidden)
        self.weight = nn.Parameter(torch.empty(heads, hidden).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(heads).uniform_(-bound, bound))


class Scores(nn.Module):
    def __init__(self, d: int, hidden: int):
        super().__init__()
        self.hidden_width = hidden
        self.hidden = nn.Linear(d, len(SCORE_HEADS) * hidden)
        self.out = ScoreOut(len(SCORE_HEADS), hidden)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, n, _ = x.shape
        hidden = F.relu(self.hidden(x)).reshape(b, n, len(SCORE_HEADS), self.hidden_width)
        return torch.einsum("bnkh,kh->bnk", hidden, self.out.weight) + self.out.bias


class Model(nn.Module):
    """ztrs_model::Model; `features` is the (N, 280) tokenizer input of its vocabulary (a buffer, not
    a parameter, as in ours)."""

    def __init__(self, c: dict, features: torch.Tensor):
        super().__init__()
        d, heads, ffn = c["d_model"], c["heads"], c["ffn_dim"]
        self.n = c["vocab_size"]
        assert features.shape == (self.n, FEATURES), features.shape
        self.register_buffer("features", features, persistent=False)
        self.is_scene = c["input"]["kind"] == "scene"
        self.before = c.get("status", {}).get("enters") == "before-decoder"
        if self.is_scene:
            self.scene = SceneEncoder(c)
        else:
            self.backbone = Backbone(c)
        self.tokenizer = Tokenizer(c["tokenizer_hidden"], d)
        self.encoder_layers = c["encoder_layers"]
        self.decoder_layers = c["decoder_layers"]
        for i in range(self.encoder_layers):
            self.add_module(f"encoder{i}", EncoderLayer(d, heads, ffn))
        for i in range(self.decoder_layers):
            self.add_module(f"decoder{i}", DecoderLayer(d, heads, ffn, c["decoder_self_attention"]))
        self.status = nn.Linear(STATUS_DIM, d)
        h = c["head_hidden"]
        self.policy = nn.ModuleList([nn.Linear(d, h), nn.Linear(h, h), nn.Linear(h, 1)])
        self.scores = Scores(d, h)

    def vocabulary_tokens(self) -> torch.Tensor:
        x = self.tokenizer(self.features).unsqueeze(0)
        for i in range(self.encoder_layers):
            x = getattr(self, f"encoder{i}")(x)
        return x

    def forward(self, image: torch.Tensor, status: torch.Tensor):
        """(policy logits (B, N), score logits (B, N, 8)) for image (B, C, H, W) and status (B, 8)."""
        b = image.shape[0]
        if self.is_scene:
            memory, mask = self.scene(image, status)
        else:
            memory, mask = self.backbone(image), None
        tokens = self.vocabulary_tokens()
        x = tokens.expand(b, -1, -1)
        st = self.status(status).unsqueeze(1)
        if self.before:
            x = x + st
        for i in range(self.decoder_layers):
            x = getattr(self, f"decoder{i}")(x, memory, mask)
        if not self.before:
            x = x + st
        p0, p1, p2 = self.policy
        policy = p2(F.relu(p1(F.relu(p0(x))))).squeeze(-1)
        return policy, self.scores(x)


def advantage(psi: torch.Tensor) -> torch.Tensor:
    psi = psi.detach()
    centred = psi - psi.mean(dim=-1, keepdim=True)
    std = psi.std(dim=-1, keepdim=True, correction=1)
    return (centred / (std + ADVANTAGE_EPS)).clamp(-ADVANTAGE_CLAMP, ADVANTAGE_CLAMP)


def ztrs_loss(policy: torch.Tensor, scores: torch.Tensor, sub_scores: torch.Tensor, psi: torch.Tensor):
    """(total, policy term, [BCE per head]) as ztrs_model::loss::ztrs_loss."""
    b = policy.shape[0]
    a = advantage(psi)
    pi = torch.softmax(policy, dim=-1)
    rl = -(a * pi).sum() / b
    total = rl
    heads = []
    for h, (name, w) in enumerate(zip(SCORE_HEADS, HEAD_WEIGHTS)):
        t = sub_scores[..., h].detach()
        if name in ("nc", "ddc"):
            t = (t >= 0.75).to(t.dtype)
        bce = F.binary_cross_entropy_with_logits(scores[..., h], t)
        total = total + w * bce
        heads.append(bce)
    return total, rl, heads


def read_config(path: str) -> dict:
    with open(path, "rb") as f:
        return tomllib.load(f)["model"]


def check(c: dict, directory: str) -> None:
    from safetensors import safe_open
    from safetensors.torch import load_file

    weights = load_file(f"{directory}/model.safetensors")
    with safe_open(f"{directory}/model.safetensors", "pt") as f:
        saved = tomllib.loads(f.metadata()["ztrs.config"])["model"]
    if saved != c:
        raise SystemExit(f"check: the checkpoint's config differs from the given one:\n{saved}\n{c}")
    inputs = load_file(f"{directory}/inputs.safetensors")
    vocabulary = weights.pop("vocabulary").numpy()
    features = inputs["features"]
    ours = torch.from_numpy(vocabulary_features(vocabulary))
    model = Model(c, features)
    model.load_state_dict(weights, strict=True)
    policy, scores = model(inputs["image"], inputs["status"])
    total, rl, heads = ztrs_loss(policy, scores, inputs["sub_scores"], inputs["psi"])
    total.backward()

    def max_abs(a: torch.Tensor, b: torch.Tensor) -> float:
        return float((a.detach() - b).abs().max())

    grad_diff, grad_scale = 0.0, 0.0
    for name, p in model.named_parameters():
        theirs = inputs[f"grad.{name}"]
        grad_diff = max(grad_diff, max_abs(p.grad, theirs))
        grad_scale = max(grad_scale, float(theirs.abs().max()))
    candle_heads = inputs["loss_heads"]
    print(
        f"check: B {policy.shape[0]}  N {policy.shape[1]}  {sum(p.numel() for p in model.parameters())} weights"
    )
    print(f"torch_vs_candle_max_abs_features: {max_abs(ours, features):.3e}")
    print(f"torch_vs_candle_max_abs_policy: {max_abs(policy, inputs['policy']):.3e}")
    print(f"torch_vs_candle_max_abs_scores: {max_abs(scores, inputs['scores']):.3e}")
    print(
        f"torch_vs_candle_max_abs_head_bce: {max(abs(float(h.detach()) - float(t)) for h, t in zip(heads, candle_heads)):.3e}"
        f"  policy_term: {abs(float(rl.detach()) - float(inputs['loss_policy'][0])):.3e}"
    )
    print(f"torch_vs_candle_max_abs_grad: {grad_diff:.3e}  (largest |gradient| {grad_scale:.3e})")
    print(f"torch_vs_candle_max_rel_grad: {grad_diff / max(grad_scale, 1e-30):.3e}")
    print(f"torch_loss: {float(total.detach()):.6f}  candle_loss: {float(inputs['loss'][0]):.6f}")


def timing(c: dict, vocab_path: str, repeats: int, batch: int, seed: int) -> None:
    n = c["vocab_size"]
    vocabulary = np.load(vocab_path)
    if vocabulary.ndim != 3 or vocabulary.shape[1:] != (40, 3) or vocabulary.shape[0] < n:
        raise SystemExit(f"{vocab_path}: {vocabulary.shape}, expected at least ({n}, 40, 3)")
    torch.manual_seed(seed)
    model = Model(c, torch.from_numpy(vocabulary_features(vocabulary[:n])))
    adam = torch.optim.Adam(model.parameters(), lr=2e-4)
    inp = c["input"]
    g = torch.Generator().manual_seed(seed)
    if inp["kind"] == "scene":
        s = c["scene"]
        tokens, width = s["agents"] + s["map_chunks"], scene_features(s) + 1

        def scene_rows() -> torch.Tensor:
            rows = torch.rand((batch, 1, tokens, width), generator=g)
            real = torch.randint(1, tokens + 1, (batch,), generator=g)
            flag = (torch.arange(tokens)[None, :] < real[:, None]).to(torch.float32)
            rows[:, 0, :, :-1] *= flag[:, :, None]
            rows[:, 0, :, -1] = flag
            return rows

        image, previous = scene_rows(), scene_rows()
    else:
        shape = (batch, inp["channels"], inp["height"], inp["width"])
        image = torch.rand(shape, generator=g)
        previous = torch.rand(shape, generator=g)
    status = torch.randn((batch, STATUS_DIM), generator=g)
    previous_status = torch.randn((batch, STATUS_DIM), generator=g)
    sub_scores = torch.ones((batch, n, len(SCORE_HEADS)))
    psi = torch.arange(batch * n, dtype=torch.float32).reshape(batch, n) / (batch * n)
    best, parts = math.inf, (0.0, 0.0, 0.0)
    for k in range(repeats + 1):
        start = time.perf_counter()
        with torch.no_grad():
            prev_policy, _ = model(previous, previous_status)
            int(prev_policy.flatten().argmax())
        del prev_policy
        policy, scores = model(image, status)
        total, _, _ = ztrs_loss(policy, scores, sub_scores, psi)
        forward = time.perf_counter() - start
        adam.zero_grad(set_to_none=True)
        total.backward()
        backward = time.perf_counter() - start - forward
        adam.step()
        elapsed = time.perf_counter() - start
        if k > 0 and elapsed < best:  # k = 0: the warm-up
            best, parts = elapsed, (forward, backward, elapsed - forward - backward)
    print(
        f"torch_train_step_ms_b{batch}: {best * 1e3:.0f}  (forwards incl. the previous frame "
        f"{parts[0] * 1e3:.0f} ms, backward {parts[1] * 1e3:.0f} ms, Adam {parts[2] * 1e3:.0f} ms)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", required=True, help="the model config TOML ([model])")
    parser.add_argument("--check", metavar="DIR", help="compare with candle's outputs in DIR")
    parser.add_argument("--vocab", default="data-fixtures/vocab/navsim_8192.npy")
    parser.add_argument("--threads", type=int, default=2, help="intra-op threads (candle's pool)")
    parser.add_argument("--repeats", type=int, default=3, help="timed steps after one warm-up")
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_num_interop_threads(1)
    c = read_config(args.config)
    print(
        f"torch {torch.__version__}  threads {torch.get_num_threads()} (inter-op "
        f"{torch.get_num_interop_threads()})  config {args.config}"
    )
    if args.check:
        check(c, args.check)
    else:
        timing(c, args.vocab, max(args.repeats, 1), args.batch, args.seed)


if __name__ == "__main__":
    main()
