// Runs an Arduino sketch on the host: setup() once, then loop() LOOPS times (default 5, or the
// first argument), against the stand-ins beside this file. Build (one line):
//   g++ -std=c++17 -I scripts/checks/arduino -DSKETCH='"path/lamp.ino"' harness.cpp
#include <cstdlib>

#include "Arduino.h"
#include SKETCH

int main(int argc, char **argv) {
  long loops = argc > 1 ? std::atol(argv[1]) : 5;
  setup();
  for (long i = 0; i < loops; i++) loop();
  return 0;
}
