// A host stand-in of the few parts of the Arduino core that softshadow's lamp sketch uses, so
// the sketch compiles with g++ and runs on the build machine (scripts/checks/70-leds.sh). Time
// is virtual: delay() advances millis() and logs the wait instead of sleeping.
#pragma once
#include <cstdint>
#include <cstdio>

#define PROGMEM
// On AVR pgm_read_byte reads flash; on the host the array is in ordinary memory.
#define pgm_read_byte(p) (*(const uint8_t *)(p))

namespace standin {
inline unsigned long now_ms = 0;
inline FILE *out = stdout;
}  // namespace standin

inline unsigned long millis() { return standin::now_ms; }
inline void delay(unsigned long ms) {
  std::fprintf(standin::out, "delay %lu\n", ms);
  standin::now_ms += ms;
}
