/* The test-vector program on rv32 (lp_vectors.h), for QEMU user mode.
 *
 * picolibc supplies libc and libm; its stdin/stdout/stderr are set up here on
 * the Linux system calls that qemu-riscv32 emulates (read 63, write 64,
 * exit 93), buffered by line, so nothing else of an operating system is used. */
#include <stdio.h>

#include "lp_vectors.h"

static long syscall3(long n, long a, long b, long c)
{
    register long a0 __asm__("a0") = a;
    register long a1 __asm__("a1") = b;
    register long a2 __asm__("a2") = c;
    register long a7 __asm__("a7") = n;
    __asm__ volatile("ecall" : "+r"(a0) : "r"(a1), "r"(a2), "r"(a7) : "memory");
    return a0;
}

static char out_buf[4096];
static int out_len;

static void flush_out(void)
{
    int off = 0;
    while (off < out_len) {
        long w = syscall3(64, 1, (long)(out_buf + off), out_len - off);
        if (w <= 0)
            break;
        off += (int)w;
    }
    out_len = 0;
}

static int put_out(char c, FILE *f)
{
    (void)f;
    out_buf[out_len++] = c;
    if (c == '\n' || out_len == (int)sizeof out_buf)
        flush_out();
    return (unsigned char)c;
}

static int put_err(char c, FILE *f)
{
    (void)f;
    syscall3(64, 2, (long)&c, 1);
    return (unsigned char)c;
}

static char in_buf[4096];
static int in_len, in_pos;

static int get_in(FILE *f)
{
    (void)f;
    if (in_pos == in_len) {
        long r = syscall3(63, 0, (long)in_buf, sizeof in_buf);
        if (r <= 0)
            return EOF;
        in_len = (int)r;
        in_pos = 0;
    }
    return (unsigned char)in_buf[in_pos++];
}

static FILE f_in = FDEV_SETUP_STREAM(NULL, get_in, NULL, _FDEV_SETUP_READ);
static FILE f_out = FDEV_SETUP_STREAM(put_out, NULL, NULL, _FDEV_SETUP_WRITE);
static FILE f_err = FDEV_SETUP_STREAM(put_err, NULL, NULL, _FDEV_SETUP_WRITE);
FILE *const stdin = &f_in;
FILE *const stdout = &f_out;
FILE *const stderr = &f_err;

void rv32_exit(int status)
{
    flush_out();
    syscall3(93, status, 0, 0);
    for (;;) {
    }
}

int main(void)
{
    return lp_vectors_main(stdin, stdout, stderr);
}
