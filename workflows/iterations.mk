# The I2SL iteration chain. Included by the top-level Makefile (`make all`).
I2SL ?= .venv/bin/i2sl

.PHONY: all
all:
	$(I2SL) zigzag out=runs/zigzag-oracle experiment.flights=1
