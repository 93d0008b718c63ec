"""The language: text → syntax tree (`parse`, `syntax`) → checked model (`resolve`, `model`).

The front end: it never imports the checking, motion or drawing stages."""
