"""Image encoders shared by the methods: one monochrome view in, a feature vector out.

* :class:`ResNet18`: He et al.'s ResNet-18 (BasicBlock x [2, 2, 2, 2]) with a
  one-channel 7x7 stride-2 first convolution and no classifier: 512 features
  per view after global average pooling (SimXR's backbone). Parameter names and
  shapes are torchvision's ``resnet18`` (conv1, bn1, layer1..4, downsample), so
  its state dict loads either way; built here because torchvision's Linux
  wheels on PyPI need a CUDA build of torch (its CPU build is not on PyPI).
  ``norm="group"`` puts GroupNorm(32) where ResNet has BatchNorm (SimXR),
  ``"batch"`` keeps BatchNorm (the paper's ablation). Random initialisation: the
  one-channel first convolution replaces ImageNet's anyway (as in SimXR's
  code), and no weights are downloaded.
* :class:`SmallCNN`: a 2x2 average pool (60x80 from 120x160), then a 5x5 and
  three 3x3 stride-2 convolutions (8-16-32-64 channels, GroupNorm(8)), 64
  features per view, about 1.3 M multiply-adds per 120x160 view (ResNet-18:
  about 0.6 G): a CPU-sized stand-in, not the paper's.
* :class:`KeypointCNN`: the small CNN's convolutions with the last one at stride
  1 (an 8x10 map from 120x160), then a spatial softmax (Levine et al., "End-to-End
  Training of Deep Visuomotor Policies", JMLR 2016): per channel the expected
  image position (x, y in [-1, 1], x right, y down) of its softmax over the map,
  beside the channel's mean activation: 3 x 64 = 192 features per view. Global
  average pooling keeps *what* a view shows but not *where*; the keypoints keep
  where (a wrist's place in the image is most of what the cameras add to the
  headset's pose).

Inputs are [N, 1, h, w] float in [0, 1] (uint8 / 255); any size that survives
the strides (120x160 gives a 4x5 map before ResNet's pooling).

:class:`SiameseEncoder` runs one backbone on every view of a frame;
:class:`JointReadout` puts a linear head after it that reads 3-D joints out of the
features (the pose-pretrained encoder's, :mod:`simxr_bench.policies.encoder`).
"""

from __future__ import annotations

import torch
from torch import nn

BACKBONES = ("resnet18", "small", "keypoints")
NORMS = ("group", "batch")


def norm_layer(kind: str, channels: int, groups: int = 32) -> nn.Module:
    if kind == "group":
        return nn.GroupNorm(min(groups, channels), channels)
    if kind == "batch":
        return nn.BatchNorm2d(channels)
    raise ValueError(f"unknown norm {kind!r}; choose one of {NORMS}")


class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int, norm: str):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = norm_layer(norm, cout)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = norm_layer(norm, cout)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), norm_layer(norm, cout))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + (x if self.downsample is None else self.downsample(x)))


class ResNet18(nn.Module):
    """ResNet-18 trunk, one input channel, 512 features out (module doc)."""

    features = 512

    def __init__(self, norm: str = "group"):
        super().__init__()
        self.conv1 = nn.Conv2d(1, 64, 7, 2, 3, bias=False)
        self.bn1 = norm_layer(norm, 64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        widths = (64, 128, 256, 512)
        cin = 64
        for i, w in enumerate(widths):
            stride = 1 if i == 0 else 2
            setattr(self, f"layer{i + 1}", nn.Sequential(BasicBlock(cin, w, stride, norm), BasicBlock(w, w, 1, norm)))
            cin = w
        self.avgpool = nn.AdaptiveAvgPool2d(1)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return torch.flatten(self.avgpool(x), 1)


class SmallCNN(nn.Module):
    """A 2x2 average pool, then four strided convolutions, 64 features out (module doc)."""

    features = 64

    def __init__(self, norm: str = "group"):
        super().__init__()
        layers: list[nn.Module] = [nn.AvgPool2d(2)]
        cin = 1
        for cout, k in ((8, 5), (16, 3), (32, 3), (64, 3)):
            layers += [
                nn.Conv2d(cin, cout, k, 2, k // 2, bias=False),
                norm_layer(norm, cout, groups=8),
                nn.ReLU(inplace=True),
            ]
            cin = cout
        self.body = nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class SpatialSoftmax(nn.Module):
    """[N, C, H, W] -> [N, 2C]: per channel the expected (x, y) of its softmax over the
    H x W positions (pixel centres spread over [-1, 1], x right, y down), with a learned
    temperature."""

    def __init__(self):
        super().__init__()
        self.log_temperature = nn.Parameter(torch.zeros(()))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, c, h, w = x.shape
        p = torch.softmax(x.reshape(n, c, h * w) / self.log_temperature.exp(), dim=-1).reshape(n, c, h, w)
        xs = torch.linspace(-1.0, 1.0, w, device=x.device, dtype=x.dtype)
        ys = torch.linspace(-1.0, 1.0, h, device=x.device, dtype=x.dtype)
        return torch.cat(((p.sum(2) * xs).sum(-1), (p.sum(3) * ys).sum(-1)), dim=1)


class KeypointCNN(nn.Module):
    """The small CNN's convolutions, the last at stride 1, then keypoints and mean
    activations: 192 features per view (module doc)."""

    channels = 64
    features = 3 * channels

    def __init__(self, norm: str = "group"):
        super().__init__()
        layers: list[nn.Module] = [nn.AvgPool2d(2)]
        cin = 1
        for i, (cout, k) in enumerate(((8, 5), (16, 3), (32, 3), (self.channels, 3))):
            last = i == 3
            layers += [nn.Conv2d(cin, cout, k, 1 if last else 2, k // 2, bias=False), norm_layer(norm, cout, groups=8)]
            if not last:  # the keypoint map stays signed: a ReLU would flatten its softmax
                layers.append(nn.ReLU(inplace=True))
            cin = cout
        self.body = nn.Sequential(*layers)
        self.keypoints = SpatialSoftmax()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        maps = self.body(x)
        return torch.cat((self.keypoints(maps), maps.mean(dim=(2, 3))), dim=1)


BACKBONE_TYPES: dict[str, type[nn.Module]] = {"resnet18": ResNet18, "small": SmallCNN, "keypoints": KeypointCNN}


def backbone_features(name: str) -> int:
    """Features per view of the backbone ``name`` (:data:`BACKBONES`)."""
    return BACKBONE_TYPES[name].features


def make_backbone(name: str, norm: str = "group") -> nn.Module:
    """A backbone by name (:data:`BACKBONES`); its ``features`` attribute is its width."""
    if name not in BACKBONE_TYPES:
        raise ValueError(f"unknown backbone {name!r}; choose one of {BACKBONES}")
    return BACKBONE_TYPES[name](norm)


class SiameseEncoder(nn.Module):
    """One backbone shared by every view; features concatenated in camera order."""

    def __init__(self, backbone: nn.Module, views: int):
        super().__init__()
        self.backbone, self.views = backbone, views
        self.features = backbone.features * views

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """``images`` [B, V, h, w] uint8 (or float in [0, 1]) -> [B, V x features]."""
        b, v, h, w = images.shape
        if v != self.views:
            raise ValueError(f"expected {self.views} views, got {v}")
        x = images.reshape(b * v, 1, h, w)
        x = x.float() / 255.0 if x.dtype == torch.uint8 else x.float()
        return self.backbone(x).reshape(b, v * self.backbone.features)


class JointReadout(nn.Module):
    """A siamese encoder (``encoder``) and a linear head (``head``) reading ``joints`` 3-D
    joints out of its features: images [B, V, h, w] -> [B, 3 x joints], (x, y, z) per joint
    in the head's frame and unit (the pose-pretrained encoder's: the headset frame, m).
    Parameter names are the pose-pretrained encoder's, so its state dict loads as it is."""

    def __init__(self, encoder: SiameseEncoder, joints: int):
        super().__init__()
        self.encoder = encoder
        self.head = nn.Linear(encoder.features, 3 * joints)
        self.features = 3 * joints

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(images))
