// The soft shadow lamp: cycles the design's lightings on a WS2812B panel.
// Written by softshadow from its LED plan (leds/patterns.json); docs/leds.md says how to wire
// the panel and flash this sketch.
//
// LEDs: {{layout}}.
// Needs the Adafruit NeoPixel library (Arduino IDE: Tools > Manage Libraries > "Adafruit
// NeoPixel"; arduino-cli: arduino-cli lib install "Adafruit NeoPixel").
//
// The colours below are the design's, 8-bit and linear (WS2812B PWM is linear, so no gamma).
// At start-up the sketch applies the white balance to them and picks the one brightness at
// which the lighting that draws most stays under MAX_CURRENT_MA; the same integer formulas as
// softshadow's, so the colours pushed equal patterns.json's "leds". Edit MAX_CURRENT_MA and
// WHITE_BALANCE here to change them without running softshadow again.

#include <Adafruit_NeoPixel.h>

#define NUM_LEDS {{leds}}
#define LIGHTINGS {{lightings}}
// The pin wired (through a ~330 ohm resistor) to the panel's DIN.
#define DATA_PIN {{data_pin}}
// How long each lighting is shown, in ms.
#define CYCLE_MS {{cycle_ms}}UL
// The most the LEDs may draw together, in mA: keep it under what the 5 V supply gives.
#define MAX_CURRENT_MA {{max_current_ma}}ULL
// A WS2812B channel at 255 draws this many mA (datasheet: 20 mA per colour).
#define MA_PER_CHANNEL {{ma_per_channel}}ULL
// Each LED's own controller draws about this much when dark.
#define IDLE_MA_PER_LED {{idle_ma_per_led}}ULL
// softshadow's brightness for these values (the sketch computes its own at start-up).
#define PLANNED_BRIGHTNESS {{brightness}}

// White balance: red, green, blue scales, 255 = unchanged (lower a channel whose tint shows).
const uint8_t WHITE_BALANCE[3] = { {{white_balance}} };

const char *const LIGHTING_NAMES[LIGHTINGS] = { {{names}} };

// Per lighting, per LED in data-line order: red, green, blue.
const uint8_t PATTERNS[LIGHTINGS][NUM_LEDS * 3] PROGMEM = {
{{patterns}}};

Adafruit_NeoPixel strip(NUM_LEDS, DATA_PIN, NEO_GRB + NEO_KHZ800);

static uint8_t brightness = 0;
static uint16_t lighting = 0;

// A channel after white balance: floor((v * w + 127) / 255).
static uint32_t balanced(uint8_t v, uint8_t w) {
  return ((uint32_t)v * w + 127) / 255;
}

// The largest brightness at which the worst lighting's estimated draw, idle included, stays
// at or under MAX_CURRENT_MA. Floors only, so the estimate bounds what is pushed.
static uint8_t capped_brightness() {
  uint64_t worst = 0;
  for (uint16_t l = 0; l < LIGHTINGS; l++) {
    uint64_t sum = 0;
    for (uint32_t i = 0; i < (uint32_t)NUM_LEDS * 3; i++) {
      sum += balanced(pgm_read_byte(&PATTERNS[l][i]), WHITE_BALANCE[i % 3]);
    }
    if (sum > worst) worst = sum;
  }
  uint64_t idle = (uint64_t)NUM_LEDS * IDLE_MA_PER_LED;
  if (MAX_CURRENT_MA <= idle) return 0;
  if (worst == 0) return 255;
  uint64_t b = (MAX_CURRENT_MA - idle) * 255 * 255 / (MA_PER_CHANNEL * worst);
  return b > 255 ? 255 : (uint8_t)b;
}

void setup() {
  strip.begin();
  strip.clear();
  strip.show();
  brightness = capped_brightness();
}

void loop() {
  for (uint32_t i = 0; i < NUM_LEDS; i++) {
    uint8_t c[3];
    for (uint8_t k = 0; k < 3; k++) {
      uint32_t v = balanced(pgm_read_byte(&PATTERNS[lighting][i * 3 + k]), WHITE_BALANCE[k]);
      c[k] = (uint8_t)(v * brightness / 255);
    }
    strip.setPixelColor(i, c[0], c[1], c[2]);
  }
  strip.show();
  delay(CYCLE_MS);
  lighting = (lighting + 1) % LIGHTINGS;
}
