"""Image augmentations applied to replay batches (pixels only), and the view the agent acts on.

:func:`make_augmentation` builds an :class:`Augmentation` from a name or a
``-``-separated chain of names, applied left to right as RAD's ``--data_augs``
(e.g. ``crop-flip``). Every random choice is drawn per sample; obs and next_obs
are augmented by separate calls, so they get independent draws (as in DrQ-v2
and RAD). Frames come as uint8 ``(B, 3 * frames, H, W)``; the kornia operations
work on float in [0, 255] and keep one draw per sample across its stacked
frames, as RAD does.

| name | what | default from |
|---|---|---|
| ``shift`` | replicate-pad 4, crop back at an integer offset | DrQ-v2 ``RandomShiftsAug(pad=4)`` |
| ``crop`` | random ``image_size`` crop of the larger render | RAD ``random_crop`` (100 -> 84) |
| ``grayscale`` | greyscale with probability 0.3 | RAD ``random_grayscale(p=.3)`` |
| ``cutout`` | one black box | RAD ``random_cutout`` (sides 10-29 px of 84) |
| ``cutout_color`` | one box of a random colour per channel | RAD ``random_cutout_color`` |
| ``flip`` | horizontal flip with probability 0.2 | RAD ``random_flip(p=.2)`` |
| ``rotate`` | rotation by 90, 180 or 270 degrees with probability 0.3 | RAD ``random_rotation(p=.3)`` |
| ``color_jitter`` | brightness, contrast, saturation 0.4, hue 0.5 | RAD ``random_color_jitter`` |
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import kornia.augmentation as K
import torch
import torch.nn as nn

# RAD draws cutout sides uniformly in [10, 30) pixels on 84x84 crops: 1.4% to 12% of the image's area.
CUTOUT_SCALE = ((10 / 84) ** 2, (29 / 84) ** 2)
CUTOUT_RATIO = (10 / 29, 29 / 10)


class RandomShift(nn.Module):
    """DrQ-v2's random shift: replicate-pad by ``pad`` and crop back at an integer offset drawn per sample.

    The reference implements it with ``grid_sample`` on an exact integer grid;
    gathering the cropped pixels directly is equivalent, works on uint8 (so the
    float conversion happens on the smaller cropped tensor) and avoids
    interpolation.
    """

    def __init__(self, pad: int = 4):
        super().__init__()
        self.pad = pad

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        n, c, h, w = images.shape
        device = images.device
        shift = torch.randint(0, 2 * self.pad + 1, (n, 2), device=device)
        # Row/column of the original image each output pixel reads; clamping is replicate padding.
        rows = (torch.arange(h, device=device) + shift[:, :1] - self.pad).clamp_(0, h - 1)
        cols = (torch.arange(w, device=device) + shift[:, 1:] - self.pad).clamp_(0, w - 1)
        index = (rows[:, :, None] * w + cols[:, None, :]).view(n, 1, h * w).expand(n, c, h * w)
        return images.reshape(n, c, h * w).gather(2, index).view(n, c, h, w)


class Geometric(nn.Module):
    """A kornia operation that moves pixels: the same draw for every channel of a sample, so for all its frames."""

    def __init__(self, op: K.AugmentationBase2D):
        super().__init__()
        self.op = op

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.op(images.float())


class PerFrameColour(nn.Module):
    """A kornia colour operation (RGB in [0, 1]) applied to each stacked frame with its sample's draw.

    The parameters are drawn for the batch, then repeated over each sample's
    frames, as RAD's ``ColorJitterLayer`` and ``random_grayscale`` do.
    """

    # Parameters that describe the whole call rather than one sample.
    _CALL_PARAMS = ("order", "forward_input_shape")

    def __init__(self, op: K.AugmentationBase2D):
        super().__init__()
        self.op = op

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        n, c, h, w = images.shape
        frames = c // 3
        params = self.op.forward_parameters(torch.Size((n, 3, h, w)))
        per_frame = {key: value if key in self._CALL_PARAMS else value.repeat_interleave(frames, dim=0)
                     for key, value in params.items()}
        per_frame["forward_input_shape"] = torch.tensor((n * frames, 3, h, w))
        rgb = images.float().reshape(n * frames, 3, h, w) / 255.0
        return (self.op(rgb, params=per_frame) * 255.0).reshape(n, c, h, w)


class RandomCutoutColour(nn.Module):
    """RAD's ``random_cutout_color``: a box (drawn as kornia's RandomErasing draws it) filled with a random colour.

    The colour is drawn per sample and per channel, as in RAD.
    """

    def __init__(self):
        super().__init__()
        self.boxes = K.RandomErasing(scale=CUTOUT_SCALE, ratio=CUTOUT_RATIO, p=1.0)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        images = images.float()
        n, c, h, w = images.shape
        box = self.boxes.forward_parameters(images.shape)
        rows = torch.arange(h, device=images.device)[None, :, None]
        cols = torch.arange(w, device=images.device)[None, None, :]
        ys, xs, heights, widths = (box[key].to(images.device).view(n, 1, 1)
                                   for key in ("ys", "xs", "heights", "widths"))
        inside = (rows >= ys) & (rows < ys + heights) & (cols >= xs) & (cols < xs + widths)
        colour = torch.randint(0, 256, (n, c, 1, 1), device=images.device).float()
        return torch.where(inside[:, None], colour, images)


def centre_crop(images: torch.Tensor, size: int) -> torch.Tensor:
    """The central ``size`` x ``size`` window of ``(B, C, H, W)`` images (RAD's ``center_crop_image``)."""
    h, w = images.shape[-2:]
    top, left = (h - size) // 2, (w - size) // 2
    return images[..., top:top + size, left:left + size]


AUGMENTATIONS: dict[str, Callable[[int], nn.Module]] = {
    "shift": lambda size: RandomShift(pad=4),
    "crop": lambda size: Geometric(K.RandomCrop((size, size))),
    "grayscale": lambda size: PerFrameColour(K.RandomGrayscale(p=0.3)),
    "cutout": lambda size: Geometric(K.RandomErasing(scale=CUTOUT_SCALE, ratio=CUTOUT_RATIO, value=0.0, p=1.0)),
    "cutout_color": lambda size: RandomCutoutColour(),
    "flip": lambda size: Geometric(K.RandomHorizontalFlip(p=0.2)),
    "rotate": lambda size: Geometric(K.RandomRotation90(times=(1, 3), p=0.3)),
    "color_jitter": lambda size: PerFrameColour(K.ColorJitter(0.4, 0.4, 0.4, 0.5, p=1.0)),
}


class Augmentation(nn.Module):
    """Random augmentations for updates (:meth:`forward`) and the deterministic view to act on (:meth:`centre_view`).

    When the environment renders larger frames than the encoder reads (RAD:
    100 -> 84), updates see random crops and acting sees the centre crop.
    """

    def __init__(self, ops: list[nn.Module], output_size: int | None = None):
        super().__init__()
        self.ops = nn.Sequential(*ops)
        self.output_size = output_size

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.ops(images)

    def centre_view(self, images: torch.Tensor) -> torch.Tensor:
        if self.output_size is None or images.shape[-1] == self.output_size:
            return images
        return centre_crop(images, self.output_size)


def make_augmentation(spec: str | None, obs_type: str, input_size: int | None = None,
                      output_size: int | None = None) -> Augmentation:
    """The augmentations ``spec`` (e.g. ``"crop"``, ``"crop-flip"``, ``"none"``).

    They map ``input_size`` frames to ``output_size``.

    States are never augmented. Only ``crop`` changes the frame size, so a
    render larger than ``output_size`` needs it.
    """
    if obs_type != "pixels":
        return Augmentation([])
    names = [] if spec in (None, "none") else str(spec).split("-")
    unknown = [name for name in names if name not in AUGMENTATIONS]
    if unknown:
        raise ValueError(
            f"Unknown augmentation {', '.join(map(repr, unknown))} in augmentation={spec!r}; expected "
            f"'none' or names from {', '.join(AUGMENTATIONS)} joined by '-' (e.g. augmentation=crop-flip)."
        )
    input_size = input_size or output_size
    output_size = output_size or input_size
    if input_size != output_size and "crop" not in names:
        raise ValueError(
            f"The environment renders {input_size}x{input_size} frames but the encoder reads "
            f"{output_size}x{output_size}, and augmentation={spec!r} has no 'crop' to go from one to the "
            f"other. Add it (e.g. augmentation=crop-{'-'.join(names) or 'flip'}) or set "
            f"render_size={output_size}."
        )
    # No size only from validation's obs=state check of the names, which builds the ops and never runs them.
    size = cast(int, output_size)
    return Augmentation([AUGMENTATIONS[name](size) for name in names], output_size)
