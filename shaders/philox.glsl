// Philox-4x32-10 (Salmon et al., "Parallel random numbers: as easy as 1, 2, 3", SC'11; the
// Random123 generator), a counter-based RNG: the random words of an element depend only on the key
// and the element's counter, never on the dispatch layout, so every device draws the same numbers.
// ops/philox.h holds the bit-exact C++ twin; keep the two in step.
#ifndef LIGHTLOC_PHILOX_GLSL
#define LIGHTLOC_PHILOX_GLSL

// Ten rounds of the Philox 4x32 S-box on `counter` under `key`.
uvec4 philox4x32_10(uvec4 counter, uvec2 key) {
  for (int round = 0; round < 10; ++round) {
    uint hi0, lo0, hi1, lo1;
    umulExtended(0xD2511F53u, counter.x, hi0, lo0);
    umulExtended(0xCD9E8D57u, counter.z, hi1, lo1);
    counter = uvec4(hi1 ^ counter.y ^ key.x, lo1, hi0 ^ counter.w ^ key.y, lo0);
    key += uvec2(0x9E3779B9u, 0xBB67AE85u);  // Weyl sequence (golden ratio, sqrt(3) - 1)
  }
  return counter;
}

// The counter of the vec4 of columns [4 * col4, 4 * col4 + 4) of `row`: word j of the result is the
// random word of column 4 * col4 + j. `stream` separates layers sharing a key, `purpose` separates
// dropout from noise (values in ops/philox.h).
uvec4 philoxTensorCounter(uint row, uint col4, uint stream, uint purpose) { return uvec4(col4, row, stream, purpose); }

// A uniform float in [0, 1) from the top 24 bits of a word (exact in fp32).
vec4 philoxUniform(uvec4 words) { return vec4(words >> 8u) * (1.0 / 16777216.0); }

#endif
