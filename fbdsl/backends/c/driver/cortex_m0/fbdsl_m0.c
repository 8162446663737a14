/*
 * fbdsl_m0.c -- run an fbdsl fixed-point controller bare-metal on an ARM Cortex-M0 (no FPU,
 * no hardware divide) and print its results through semihosting.
 *
 * For qemu's BBC micro:bit board (nRF51, Cortex-M0; flash at 0, 16 KB RAM at 0x20000000):
 *
 *   arm-none-eabi-gcc -mcpu=cortex-m0 -mthumb -O2 -ffreestanding -nostdlib \
 *       -T microbit.ld -I DIR -DFBDSL_CONTROLLER=koala_fb_fixed \
 *       fbdsl_m0.c rows.c DIR/koala_fb_fixed.c -lgcc -o koala_fb_m0.elf
 *   qemu-system-arm -M microbit -nographic -semihosting-config enable=on,target=native \
 *       -kernel koala_fb_m0.elf
 *
 * rows.c defines the inputs: `const NAME_inputs fbdsl_rows[]` and `const int fbdsl_num_rows`
 * (integers in the header's formats).  Output: one line per row, the results as decimal
 * integers separated by commas; then the program exits through semihosting.  No libc: a
 * vector table, a reset handler and semihosting calls (BKPT 0xAB) are all it needs.
 */
#include <stdint.h>

#define FB_CAT_(a, b) a##b
#define FB_CAT(a, b) FB_CAT_(a, b)
#define FB(suffix) FB_CAT(FBDSL_CONTROLLER, suffix)
#define FB_STR_(x) #x
#define FB_STR(x) FB_STR_(x)
#include FB_STR(FBDSL_CONTROLLER.h)

extern const FB(_inputs) fbdsl_rows[];
extern const int fbdsl_num_rows;

static int semihost(int op, uintptr_t arg)
{
    register int r0 __asm__("r0") = op;
    register uintptr_t r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void put(const char *s)
{
    semihost(0x04, (uintptr_t)s);                    /* SYS_WRITE0 */
}

/* v in decimal at the end of buf (no division instruction on the M0: libgcc's). */
static char *decimal(int32_t v, char *end)
{
    uint32_t u = v < 0 ? 0u - (uint32_t)v : (uint32_t)v;
    *--end = '\0';
    do {
        *--end = (char)('0' + u % 10u);
        u /= 10u;
    } while (u != 0u);
    if (v < 0) {
        *--end = '-';
    }
    return end;
}

int main(void)
{
    int i;
    for (i = 0; i < fbdsl_num_rows; ++i) {
        FB(_outputs) out;
        const int32_t *r = (const int32_t *)&out;
        unsigned j;
        char buf[16];
        FB(_step)(&fbdsl_rows[i], &out);
        for (j = 0; j < sizeof out / sizeof(int32_t); ++j) {
            put(decimal(r[j], buf + sizeof buf));
            put(j + 1 < sizeof out / sizeof(int32_t) ? "," : "\n");
        }
    }
    return 0;
}

void fbdsl_reset(void)
{
    main();
    semihost(0x18, 0x20026u);       /* SYS_EXIT, ADP_Stopped_ApplicationExit: status 0 */
    for (;;) {
    }
}

static void fbdsl_fault(void)
{
    put("fault\n");
    semihost(0x18, 0x20024u);       /* SYS_EXIT, ADP_Stopped_InternalError: status 1 */
    for (;;) {
    }
}

/* Initial stack pointer (top of the 16 KB RAM), reset, NMI, hard fault. */
__attribute__((section(".vectors"), used))
static const uintptr_t fbdsl_vectors[4] = {
    0x20004000u, (uintptr_t)fbdsl_reset, (uintptr_t)fbdsl_fault, (uintptr_t)fbdsl_fault,
};
