# Builds of the board's portable core (core/) that run on a PC:
#   make -C firmware host    build/host/lp_host         (Debian gcc)
#   make -C firmware rv32    build/rv32/lp_vectors.elf  (gcc-riscv64-unknown-elf + picolibc, run with qemu-riscv32)
#   make -C firmware toolchain   installs those Debian packages (apt-get; root)
# The ESP32 sketch (esp32/) is built with arduino-cli: see docs/hardware.md.
# BUILD=dir puts the outputs elsewhere (the tests use a temporary folder).

BUILD    ?= build
CORE     := core/lp_rng.c core/lp_spindle.c core/lp_protocol.c core/lp_schedule.c
HEADERS  := $(wildcard core/*.h host/*.h)
CFLAGS   := -std=c99 -O2 -Wall -Wextra -Werror -Icore -Ihost
RV_CC    := riscv64-unknown-elf-gcc
# rv32imafc/ilp32f: a 32-bit core with a single-precision FPU, like the ESP32's.
RV_ARCH  ?= -march=rv32imafc -mabi=ilp32f
RV_FLAGS := -DLP_SAMPLE_POOL=65536 --specs=picolibc.specs -nostartfiles $(RV_ARCH) -ffunction-sections -fdata-sections \
            -Wl,--gc-sections -Wl,--defsym=__flash_size=0x400000 -Wl,--defsym=__ram_size=0x1000000
PACKAGES := gcc make gcc-riscv64-unknown-elf picolibc-riscv64-unknown-elf qemu-user

.PHONY: host rv32 toolchain clean

host: $(BUILD)/host/lp_host

rv32: $(BUILD)/rv32/lp_vectors.elf

$(BUILD)/host/lp_host: $(CORE) host/lp_vectors.c host/lp_host.c $(HEADERS)
	@mkdir -p $(@D)
	gcc $(CFLAGS) -o $@ $(CORE) host/lp_vectors.c host/lp_host.c -lm

$(BUILD)/rv32/lp_vectors.elf: $(CORE) host/lp_vectors.c host/rv32_main.c host/rv32_start.S $(HEADERS)
	@mkdir -p $(@D)
	$(RV_CC) $(CFLAGS) $(RV_FLAGS) -o $@ host/rv32_start.S $(CORE) host/lp_vectors.c host/rv32_main.c -lm

toolchain:
	sh tools/install-toolchain.sh $(PACKAGES)

clean:
	rm -rf $(BUILD)
