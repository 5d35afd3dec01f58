"""Driver for ESP32 magnetic tactile pads over serial (vt1, csv, anyskin) publishing per-taxel TaxelArray readings."""
