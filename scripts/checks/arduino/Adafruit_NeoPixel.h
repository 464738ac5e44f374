// A host stand-in of the Adafruit NeoPixel library's API as softshadow's lamp sketch uses it:
// it keeps the pixel buffer and, on show(), logs every LED's colour in index order (one line:
// "show MS R,G,B R,G,B ...") for the checker to compare with leds/patterns.json.
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "Arduino.h"

typedef uint16_t neoPixelType;
#define NEO_GRB ((1 << 6) | (1 << 4) | (0 << 2) | (2))
#define NEO_KHZ800 0x0000

class Adafruit_NeoPixel {
 public:
  Adafruit_NeoPixel(uint16_t n, int16_t pin, neoPixelType type)
      : pixels_(3 * (size_t)n, 0), pin_(pin), type_(type) {}
  void begin() {
    begun_ = true;
    std::fprintf(standin::out, "begin %u %d %u\n", numPixels(), pin_, type_);
  }
  void clear() { std::fill(pixels_.begin(), pixels_.end(), 0); }
  uint16_t numPixels() const { return (uint16_t)(pixels_.size() / 3); }
  void setPixelColor(uint16_t n, uint8_t r, uint8_t g, uint8_t b) {
    // The real library ignores an index past the end; a sketch that writes one is wrong.
    if (n >= numPixels()) {
      std::fprintf(stderr, "setPixelColor(%u) past the %u LEDs\n", n, numPixels());
      std::exit(3);
    }
    pixels_[3 * (size_t)n] = r;
    pixels_[3 * (size_t)n + 1] = g;
    pixels_[3 * (size_t)n + 2] = b;
  }
  void show() {
    if (!begun_) {
      std::fprintf(stderr, "show() before begin()\n");
      std::exit(3);
    }
    std::fprintf(standin::out, "show %lu", millis());
    for (size_t i = 0; i < pixels_.size(); i += 3) {
      std::fprintf(standin::out, " %u,%u,%u", pixels_[i], pixels_[i + 1], pixels_[i + 2]);
    }
    std::fprintf(standin::out, "\n");
  }

 private:
  std::vector<uint8_t> pixels_;
  int16_t pin_;
  neoPixelType type_;
  bool begun_ = false;
};
