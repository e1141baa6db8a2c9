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
	andi	t2, t1, -4
2:	andi	t3, t0, 3		/* bytes up to a word boundary, */
	beqz	t3, 3f
	bgeu	t0, t1, 5f
	sb	zero, 0(t0)
	addi	t0, t0, 1
	j	2b
3:	bgeu	t0, t2, 4f		/* then words, */
	sw	zero, 0(t0)
	addi	t0, t0, 4
	j	3b
4:	bgeu	t0, t1, 5f		/* then the bytes left */
	sb	zero, 0(t0)
	addi	t0, t0, 1
	j	4b
5:	la	sp, rv32_stack_top
	la	tp, __tls_base
	call	main
	call	rv32_exit
1:	j	1b

	.bss
	.balign 16
	.space	65536
rv32_stack_top:
