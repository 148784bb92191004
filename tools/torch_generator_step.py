"""PyTorch reference of one curve-generator training step, the shapes of
`crates/motionenc-train/examples/generator_step.rs` (its Rust twin in burn), beside it:

    cargo build --release -p motionenc-train --example generator_step
    python3 tools/torch_generator_step.py --burn target/release/examples/generator_step

One step: the generator (keys, gap and tangents -> 256 -> 256 -> mean and log-variance of the
curve parameters, ELU), a sampled curve through the keys at a window's frames, the default
model's frozen decoder (weights read from `crates/motionenc-core/models/default.safetensors`),
the latent and feature MSEs, the KL term, and the joint-position term (forward kinematics of
the decoded poses through the model's skeleton against given true positions); backward;
gradients clipped to norm 1 per tensor and Adam (lr 1e-3, eps 1e-5), as burn's optimiser does.
Random inputs of the shapes training has: 64 windows of `gap + 1` frames. PyTorch runs on 2
threads, the machine's cores. Extends `../shared/tools/torch_vae.py` (the VAE's step).

With `--burn EXE` it runs the burn step first with the same arguments and prints both
results and their ratio.
"""

import argparse
import json
import math
import os
import struct
import subprocess
import sys
import time

import torch

torch.set_num_threads(2)
torch.manual_seed(42)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODEL = os.path.join(ROOT, "crates/motionenc-core/models/default.safetensors")


def read_model(path):
    """The metadata and the tensors (as float32) of a safetensors file."""
    data = open(path, "rb").read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8 : 8 + n])
    meta = header.pop("__metadata__")
    base = 8 + n
    dtypes = {"F16": torch.float16, "F32": torch.float32}
    tensors = {}
    for name, t in header.items():
        a, b = t["data_offsets"]
        raw = bytearray(data[base + a : base + b])
        tensors[name] = torch.frombuffer(raw, dtype=dtypes[t["dtype"]]).float().reshape(t["shape"])
    return meta, tensors


def quat_to_matrix(q):
    x, y, z, w = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


class Kinematics:
    """Joint positions below the root, in its frame, of normalised features, as
    `motionenc_train::fk::Kinematics` computes them (written as one would in PyTorch: one batched
    3 x 3 product per joint)."""

    def __init__(self, layout, mean, std):
        joints = layout["skeleton"]["joints"]
        root, body = layout["root"], layout["body_joints"]
        index = {}
        self.joints = []  # (parent index in this list or None, body index or None, rest, offset)
        for j, joint in enumerate(joints):
            if j == root:
                parent = None
            elif joint["parent"] in index:
                parent = index[joint["parent"]]
            else:
                continue
            k = body.index(j) if j in body else None
            rest = None if k is not None else torch.tensor(quat_to_matrix(layout["rest_rotations"][j]))
            offset = torch.tensor(joint["offset"] if parent is not None else [0.0, 0.0, 0.0])
            index[j] = len(self.joints)
            self.joints.append((parent, k, rest, offset))
        self.mean, self.std = mean, std

    def positions(self, x):
        n = x.shape[0]
        raw = (x * self.std + self.mean).view(n, -1, 6)
        a, b = raw[..., :3], raw[..., 3:]
        ex = a / torch.sqrt((a * a).sum(-1, keepdim=True) + 1e-12)
        u = b - ex * (ex * b).sum(-1, keepdim=True)
        ey = u / torch.sqrt((u * u).sum(-1, keepdim=True) + 1e-12)
        ez = torch.cross(ex, ey, dim=-1)
        rotations = torch.stack([ex, ey, ez], -1)  # [n, K, 3, 3], columns x, y, z
        frames, positions = [], []
        for parent, k, rest, offset in self.joints:
            r = rotations[:, k] if k is not None else rest.expand(n, 3, 3)
            if parent is None:
                frames.append(r)
                positions.append(torch.zeros(n, 3))
            else:
                f = frames[parent]
                frames.append(f @ r)
                positions.append(positions[parent] + f @ offset)
        return torch.stack(positions, 1)


class Decoder:
    def __init__(self, t):
        self.layers = [(t[f"vae.{n}.weight"], t[f"vae.{n}.bias"]) for n in ("dec1", "dec2", "out")]
        self.linear = (t["vae.dec_linear.weight"], t["vae.dec_linear.bias"]) if "vae.dec_linear.weight" in t else None

    def __call__(self, z):
        (w1, b1), (w2, b2), (w3, b3) = self.layers
        h = torch.nn.functional.elu(z @ w1 + b1)
        h = torch.nn.functional.elu(h @ w2 + b2)
        x = h @ w3 + b3
        if self.linear is not None:
            x = x + z @ self.linear[0] + self.linear[1]
        return x


def param_count(kind, latent):
    return 4 * latent if kind == "bezier4" else latent + 3 * sines(kind) * latent


def sines(kind):
    return {"sine3": 3, "sine6": 6}[kind]


class Generator(torch.nn.Module):
    def __init__(self, inputs, hidden, params):
        super().__init__()
        self.l1 = torch.nn.Linear(inputs, hidden)
        self.l2 = torch.nn.Linear(hidden, hidden)
        self.mean = torch.nn.Linear(hidden, params)
        self.logvar = torch.nn.Linear(hidden, params)
        with torch.no_grad():
            self.mean.weight.mul_(0.01)
            self.logvar.weight.mul_(0.01)
            self.logvar.bias.fill_(-4.0)

    def forward(self, x):
        h = torch.nn.functional.elu(self.l2(torch.nn.functional.elu(self.l1(x))))
        return self.mean(h), self.logvar(h)


def curves(kind, p, z0, z1, s):
    b, latent = z0.shape
    frames = s.shape[0]
    if kind == "bezier4":
        u = (torch.arange(1, 5, dtype=torch.float32) / 5).view(1, 4, 1)
        inner = z0[:, None] + (z1 - z0)[:, None] * u + p.view(b, 4, latent)
        points = torch.cat([z0[:, None], inner, z1[:, None]], 1)
        binom = torch.tensor([1.0, 5.0, 10.0, 10.0, 5.0, 1.0])
        k = torch.arange(6, dtype=torch.float32)
        basis = binom * s[:, None] ** k * (1 - s[:, None]) ** (5 - k)  # [frames, 6]
        return basis @ points
    n = sines(kind)
    c = p[:, :latent]
    a = p[:, latent : latent + n * latent].view(b, 1, n, latent)
    w = p[:, latent + n * latent : latent + 2 * n * latent]
    phi = p[:, latent + 2 * n * latent :].view(b, 1, n, latent)
    base = (math.pi * torch.arange(1, n + 1, dtype=torch.float32)).repeat_interleave(latent).view(1, n * latent)
    freq = (w + base).view(b, 1, n, latent)
    waves = torch.sin(freq * s.view(1, frames, 1, 1) + phi) * a
    line = z0[:, None] + (z1 - z0)[:, None] * s.view(1, frames, 1)
    return waves.sum(2) + line + c[:, None]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", nargs="?", default="bezier4", choices=["bezier4", "sine3", "sine6"])
    ap.add_argument("gap", nargs="?", type=int, default=30)
    ap.add_argument("steps", nargs="?", type=int, default=100)
    ap.add_argument("--burn", help="the generator_step example to run first, beside this one")
    args = ap.parse_args()
    burn = None
    if args.burn:
        out = subprocess.run([args.burn, args.kind, str(args.gap), str(args.steps)], capture_output=True, text=True, check=True)
        burn = next(line for line in out.stdout.splitlines() if line.startswith("RESULT"))
        print(burn)

    meta, t = read_model(MODEL)
    layout, info = json.loads(meta["layout"]), json.loads(meta["info"])
    latent, windows, hidden, warm = info["latent"], 64, 256, 10
    mean, std = t["norm.mean"], t["norm.std"]
    dims, frames = mean.shape[0], args.gap + 1
    fk = Kinematics(layout, mean, std)
    decoder = Decoder(t)
    net = Generator(4 * latent + 1, hidden, param_count(args.kind, latent))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, eps=1e-5)
    s = torch.arange(frames, dtype=torch.float32) / (frames - 1)
    batches = []
    for _ in range(8):
        features = torch.randn(windows * frames, dims)
        with torch.no_grad():
            truth = fk.positions(features)
        batches.append((torch.randn(windows, 4 * latent + 1), torch.randn(windows, latent), torch.randn(windows, latent),
                        torch.randn(windows, frames, latent), features, truth))
    line_error = (1.0, 100.0)
    for step in range(args.steps + warm):
        if step == warm:
            t0 = time.perf_counter()
        inputs, z0, z1, zs, xs, truth = batches[step % len(batches)]
        opt.zero_grad(set_to_none=True)
        mu, logvar = net(inputs)
        p = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)
        z = curves(args.kind, p, z0, z1, s)
        scale = 1.0 / (line_error[0] + 1e-6)
        lat = ((z - zs) ** 2).mean() * scale
        decoded = decoder(z.reshape(windows * frames, latent))
        pose = ((decoded - xs) ** 2).mean() * scale
        kl = (-0.5 * (1 + logvar - mu**2 - logvar.exp()).sum(1)).mean()
        position = ((fk.positions(decoded) - truth) ** 2).mean() / (line_error[1] + 1e-6)
        loss = lat + pose + 1e-4 * kl + position
        loss.backward()
        for q in net.parameters():
            torch.nn.utils.clip_grad_norm_([q], 1.0)
        opt.step()
        last = loss.item()
    ms = (time.perf_counter() - t0) * 1e3 / args.steps
    print(f"RESULT torch={torch.__version__} threads={torch.get_num_threads()} kind={args.kind} gap={args.gap} "
          f"windows={windows} latent={latent} hidden={hidden} joints={len(fk.joints)} train_ms_per_step={ms:.3f} loss={last:.5f}")
    if burn:
        ours = float(burn.split("train_ms_per_step=")[1].split()[0])
        print(f"RATIO burn/torch {ours / ms:.2f}")


main()
