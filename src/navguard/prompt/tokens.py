"""Prompt token counts: text exactly by GPT-4o's tokenizer, images by OpenAI's published rule.

Text is counted with GPT-4o's ``o200k_base`` encoding, offline:

1. ``bpe-openai`` (extra ``navguard[tokens]``; MIT; GitHub's Rust BPE with a tiktoken-compatible
   API, ~40 MB wheel) ships the encoding inside its wheel, so it never downloads anything;
2. else tiktoken, when its own cache already holds ``o200k_base`` (tiktoken downloads the file
   on first use, which fails offline, so an empty cache is not used);
3. else the common estimate of 4 characters per token (OpenAI's rule of thumb for English),
   which :func:`tokenizer_name` then reports as ``estimate:4chars`` wherever counts are shown.

Special-token text inside a prompt (an attacker may write ``<|endoftext|>``) is counted as
plain text, as the API does. Each message adds 3 tokens of framing and the reply is primed
with 3 more (OpenAI cookbook, "How to count tokens with tiktoken").

Images (OpenAI vision pricing, chat completions): ``detail="low"`` costs 85 tokens;
``"high"`` (and ``"auto"``, counted as high) scales the image to fit in 2048 x 2048, then
down so its shortest side is at most 768 px, and costs 85 + 170 per 512-px tile.
"""

from __future__ import annotations

import base64
import hashlib
import io
import math
import os
import tempfile
from collections.abc import Callable
from functools import lru_cache

from PIL import Image

from navguard.prompt.base import Prompt

CHARS_PER_TOKEN = 4.0
"""Fallback estimate when no tokenizer is available (OpenAI: ~4 characters per token)."""

MESSAGE_OVERHEAD = 3
REPLY_PRIMING = 3
LOW_DETAIL_TOKENS = 85
TILE_TOKENS = 170
_O200K_URL = "https://openaipublic.blob.core.windows.net/encodings/o200k_base.tiktoken"


def _tiktoken_cached() -> bool:
    """True when tiktoken would load o200k_base from its local cache (no download)."""
    if "TIKTOKEN_CACHE_DIR" in os.environ:
        cache_dir = os.environ["TIKTOKEN_CACHE_DIR"]
    elif "DATA_GYM_CACHE_DIR" in os.environ:
        cache_dir = os.environ["DATA_GYM_CACHE_DIR"]
    else:
        cache_dir = os.path.join(tempfile.gettempdir(), "data-gym-cache")
    if not cache_dir:
        return False
    return os.path.exists(os.path.join(cache_dir, hashlib.sha1(_O200K_URL.encode()).hexdigest()))


@lru_cache(maxsize=1)
def _counter() -> tuple[str, Callable[[str], int] | None]:
    """(name, count function) of the best o200k_base tokenizer available offline."""
    try:
        import bpe_openai
    except ImportError:
        pass
    else:
        bpe = bpe_openai.get_encoding("o200k_base")
        return "bpe-openai:o200k_base", lambda text: len(bpe.encode(text, disallowed_special=()))
    try:
        import tiktoken
    except ImportError:
        return ESTIMATE, None
    if not _tiktoken_cached():
        return ESTIMATE, None
    enc = tiktoken.get_encoding("o200k_base")
    return "tiktoken:o200k_base", lambda text: len(enc.encode(text, disallowed_special=()))


ESTIMATE = "estimate:4chars"
"""The name of the fallback counter (no o200k_base tokenizer installed: pip install navguard[tokens])."""


def tokenizer_name() -> str:
    """Which text counter is in use: ``bpe-openai:o200k_base``, ``tiktoken:o200k_base`` or
    ``estimate:4chars`` (an estimate, not a count)."""
    return _counter()[0]


def text_tokens(text: str) -> int:
    """Tokens of ``text`` by o200k_base, or ceil(len / 4) when no tokenizer is installed."""
    count = _counter()[1]
    if count is not None:
        return count(text)
    return math.ceil(len(text) / CHARS_PER_TOKEN)


def image_tokens(width: int, height: int, detail: str = "low") -> int:
    """OpenAI's published image-token rule for GPT-4o-class models."""
    if detail == "low":
        return LOW_DETAIL_TOKENS
    w, h = float(width), float(height)
    if max(w, h) > 2048:
        s = 2048 / max(w, h)
        w, h = w * s, h * s
    if min(w, h) > 768:
        s = 768 / min(w, h)
        w, h = w * s, h * s
    tiles = math.ceil(int(w) / 512) * math.ceil(int(h) / 512)
    return LOW_DETAIL_TOKENS + TILE_TOKENS * tiles


def data_url_size(url: str) -> tuple[int, int]:
    """(width, height) of a base64 ``data:`` image URL (reads the header only)."""
    if not url.startswith("data:") or "," not in url:
        raise ValueError("image URL is not a base64 data URL")
    raw = base64.b64decode(url.split(",", 1)[1])
    with Image.open(io.BytesIO(raw)) as img:
        return img.size


def _content_tokens(content: object) -> int:
    if content is None:
        return 0
    if isinstance(content, str):
        return text_tokens(content)
    total = 0
    for part in content:  # type: ignore[attr-defined]
        if part["type"] == "text":
            total += text_tokens(part["text"])
        elif part["type"] == "image_url":
            img = part["image_url"]
            detail = img.get("detail", "auto")
            if detail == "low":
                total += LOW_DETAIL_TOKENS
            else:
                total += image_tokens(*data_url_size(img["url"]), detail=detail)
        else:
            raise ValueError(f"unknown message part type {part['type']!r}")
    return total


def estimate_prompt_tokens(prompt: Prompt) -> int:
    """Prompt tokens of one brain call: message texts, framing and images. An assembled (lazy)
    prompt is counted from its layout, so counting encodes no image (the count is the same)."""
    total = REPLY_PRIMING
    layout = prompt.layout
    if layout is not None:
        from navguard.prompt.assemble import image_size

        user = 0
        texts = [prompt.part_value(k, v) for k, v in layout.user if k != "image"]
        if layout.joined:
            user = text_tokens("\n".join(str(t) for t in texts))
        else:
            user = sum(text_tokens(str(t)) for t in texts)
            for kind, name in layout.user:
                if kind == "image":
                    user += LOW_DETAIL_TOKENS if layout.detail == "low" else image_tokens(
                        *image_size(prompt.observation, name), detail=layout.detail)
        return total + 2 * MESSAGE_OVERHEAD + text_tokens(layout.system) + user
    for msg in prompt.messages:
        total += MESSAGE_OVERHEAD + _content_tokens(msg.get("content"))
    return total
