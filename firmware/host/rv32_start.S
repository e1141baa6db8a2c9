/* Entry of the rv32 test-vector program under QEMU user mode (qemu-riscv32).
 * picolibc's crt0 writes machine-mode CSRs (mstatus), which user mode forbids,
 * and its data copy reads the load address, which QEMU does not map (it loads
 * .data at its run address already), but it maps .data's page over the first
 * bytes of .bss, so .bss is cleared here. Then gp, a stack of our own, the TLS
 * pointer picolibc's errno needs, main and the Linux exit call. */
	.section .text.init,"ax"
	.global _start
_start:
	.option push
	.option norelax
	la	gp, __global_pointer$
	.option pop
	la	t0, __bss_start
	la	t1, __bss_end
2:	bgeu	t0, t1, 3f
	sb	zero, 0(t0)
	addi	t0, t0, 1
	j	2b
3:	la	sp, rv32_stack_top
	la	tp, __tls_base
	call	main
	call	rv32_exit
1:	j	1b

	.bss
	.balign 16
	.space	65536
rv32_stack_top:
