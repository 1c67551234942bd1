"""Instruction vocabulary and tokenisation in VLN-CE's ``instruction_vocab`` layout."""

from __future__ import annotations

import re
from dataclasses import dataclass

PAD, UNK = "<PAD>", "<UNK>"
_TOKEN = re.compile(r"[a-z0-9]+|[.,;!?]")


def tokenize(text: str) -> list[str]:
    """Lower-cased words and punctuation marks."""
    return _TOKEN.findall(text.lower())


@dataclass(frozen=True)
class Vocab:
    """Word list with <PAD> = 0 and <UNK> = 1, as VLN-CE's R2R vocabulary."""

    words: tuple[str, ...]

    @classmethod
    def build(cls, texts) -> Vocab:
        seen = sorted({tok for text in texts for tok in tokenize(text)})
        return cls((PAD, UNK, *[w for w in seen if w not in (PAD, UNK)]))

    @property
    def stoi(self) -> dict[str, int]:
        return {w: i for i, w in enumerate(self.words)}

    def encode(self, text: str) -> list[int]:
        stoi = self.stoi
        return [stoi.get(tok, 1) for tok in tokenize(text)]

    def to_dict(self) -> dict:
        """VLN-CE's ``instruction_vocab`` dictionary."""
        stoi = self.stoi
        return {"word_list": list(self.words), "word2idx_dict": stoi, "itos": list(self.words),
                "stoi": stoi, "num_vocab": len(self.words), "UNK_INDEX": 1, "PAD_INDEX": 0}

    @classmethod
    def from_dict(cls, d: dict) -> Vocab:
        return cls(tuple(d.get("word_list") or d["itos"]))
