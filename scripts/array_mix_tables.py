#!/usr/bin/env python3
"""Writes libstm/src/fields/array_mix_tables.h: the constant tables of residual model 1
of the array coder (array_codec.c, issue 15; bench/prototypes/field_rate/mixing.py):

  stm__fm_stretch[i]  round(256 ln(p / (1 - p))) for p = (i + 0.5) / 4096, i = 0..4095
  stm__fm_squash[j]   round(4096 / (1 + exp(-t / 256))) for t = j - 2048, j = 0..4095
  stm__fm_rate[n]     round(65536 / (n + 1.5)) for n = 0..62, and 1024 (1/64) at 63

The tables are constants so that the coder itself is integer arithmetic only: every
machine and compiler gives the same bits.  Run from the repository's root:
    python3 scripts/array_mix_tables.py"""
import math
import os


def rows(values, per=16):
    out = []
    for i in range(0, len(values), per):
        out.append("    " + ", ".join(str(v) for v in values[i:i + per]) + ",")
    return "\n".join(out)


def main():
    stretch = [int(round(256 * math.log((i + 0.5) / (4096 - (i + 0.5))))) for i in range(4096)]
    squash = [int(round(4096 / (1 + math.exp(-(j - 2048) / 256.0)))) for j in range(4096)]
    rate = [int(round(65536 / (n + 1.5))) for n in range(63)] + [1024]
    text = f"""/*
 * array_mix_tables.h - constant tables of the array coder's residual model 1
 * (array_codec.c), written by scripts/array_mix_tables.py; do not edit.
 *
 * stm__fm_stretch[i]: round(256 ln(p / (1 - p))), p = (i + 0.5) / 4096 (the logit of a
 * 12-bit probability, in 1/256);
 * stm__fm_squash[j]: round(4096 / (1 + exp(-(j - 2048) / 256))) (its inverse, a 12-bit
 * probability, for logits -2048/256 .. 2047/256);
 * stm__fm_rate[n]: round(65536 / (n + 1.5)), 1024 from n = 63 on (a binary context's
 * adaptation rate after n bits, in 1/65536, never under 1/64).
 */
#ifndef STM_ARRAY_MIX_TABLES_H
#define STM_ARRAY_MIX_TABLES_H

#include <stdint.h>

static const int16_t stm__fm_stretch[4096] = {{
{rows(stretch)}
}};

static const uint16_t stm__fm_squash[4096] = {{
{rows(squash)}
}};

static const uint16_t stm__fm_rate[64] = {{
{rows(rate)}
}};

#endif /* STM_ARRAY_MIX_TABLES_H */
"""
    path = os.path.join("libstm", "src", "fields", "array_mix_tables.h")
    with open(path, "w") as f:
        f.write(text)


if __name__ == "__main__":
    main()
