// C interface to a Verilated cbm_serial (the machine behind its serial link and UART),
// loaded by host/device/verilator_serial.py with ctypes.
//
// The harness plays the far end of the serial line at the bit level: bytes pushed with
// cbms_push() are sent on the top's rx input as 8N1 characters, back to back; the top's tx
// output is sampled in the middle of every bit and decoded into bytes, which cbms_run()
// hands back.  The host's bit period, `period` 1/256 clock cycles (the board's `divisor`
// times 256, or a host whose baud is a little off), is kept to the fraction: each bit lasts
// the whole cycles it has reached, the rest is carried to the next.  Time passes only
// inside cbms_run().
#include <cstdint>
#include <deque>
#include "Vcbm_serial.h"
#include "verilated.h"

namespace {
struct Handle {
    VerilatedContext* ctx;
    Vcbm_serial* top;
    uint64_t cycle;
    int period;                               // the host's bit period, 1/256 cycles
    // host -> device: the character being sent
    std::deque<uint8_t> queue;
    bool sending;
    uint16_t shift;
    int bits, timer;
    int tfrac;                                // 1/256 cycles carried to the next bit
    // device -> host: the character being received
    int rstate, rtimer, rbit, rfrac;
    uint8_t rshift;
    std::deque<uint8_t> received;
    uint64_t framing_errors;
};

// The cycles until the next bit edge, `fraction` carrying the part of a cycle left over.
int bit_cycles(int& fraction, int length) {
    fraction += length;
    const int cycles = fraction >> 8;
    fraction &= 0xFF;
    return cycles;
}

void step(Handle* h) {
    Vcbm_serial* t = h->top;
    if (!h->sending && !h->queue.empty()) {
        h->shift = static_cast<uint16_t>((1u << 9) | (h->queue.front() << 1));
        h->queue.pop_front();
        h->sending = true;
        h->bits = 10;
        h->timer = bit_cycles(h->tfrac, h->period);
    }
    t->rx = h->sending ? (h->shift & 1) : 1;
    t->clk = 0;
    t->eval();
    t->clk = 1;
    t->eval();
    h->cycle++;
    if (h->sending && --h->timer == 0) {
        h->shift >>= 1;
        if (--h->bits == 0) h->sending = false;
        else h->timer = bit_cycles(h->tfrac, h->period);
    }
    const int line = t->tx;
    switch (h->rstate) {
    case 0:                                   // idle: wait for a start bit
        if (!line) { h->rstate = 1; h->rfrac = 0; h->rtimer = bit_cycles(h->rfrac, h->period / 2); }
        break;
    case 1:                                   // the middle of the start bit
        if (--h->rtimer <= 0) {
            if (line) h->rstate = 0;
            else {
                h->rstate = 2; h->rbit = 0; h->rshift = 0;
                h->rtimer = bit_cycles(h->rfrac, h->period);
            }
        }
        break;
    case 2:                                   // the middle of each data bit
        if (--h->rtimer <= 0) {
            h->rshift |= static_cast<uint8_t>(line << h->rbit);
            h->rtimer = bit_cycles(h->rfrac, h->period);
            if (++h->rbit == 8) h->rstate = 3;
        }
        break;
    default:                                  // the middle of the stop bit
        if (--h->rtimer <= 0) {
            if (line) h->received.push_back(h->rshift);
            else h->framing_errors++;
            h->rstate = 0;
        }
    }
}
}

extern "C" {

// `period`: the host's bit period in 1/256 clock cycles (256 * divisor: the board's baud).
void* cbms_new(int period) {
    Handle* h = new Handle();
    h->ctx = new VerilatedContext;
    h->top = new Vcbm_serial(h->ctx);
    h->cycle = 0;
    h->period = period;
    h->tfrac = 0;
    h->sending = false;
    h->rstate = 0;
    h->framing_errors = 0;
    Vcbm_serial* t = h->top;
    t->clk = 0;
    t->rst = 0;
    t->rx = 1;
    t->eval();
    return h;
}

void cbms_free(void* p) {
    Handle* h = static_cast<Handle*>(p);
    h->top->final();
    delete h->top;
    delete h->ctx;
    delete h;
}

void cbms_push(void* p, const uint8_t* data, int n) {
    Handle* h = static_cast<Handle*>(p);
    for (int i = 0; i < n; ++i) h->queue.push_back(data[i]);
}

// Run `cycles` clock cycles; copy up to `cap` received bytes into `out`; returns how many.
int cbms_run(void* p, uint64_t cycles, uint8_t* out, int cap) {
    Handle* h = static_cast<Handle*>(p);
    for (uint64_t i = 0; i < cycles; ++i) step(h);
    int n = 0;
    while (n < cap && !h->received.empty()) {
        out[n++] = h->received.front();
        h->received.pop_front();
    }
    return n;
}

// Bytes still to be sent to the device (queued or on the line).
int cbms_pending(void* p) {
    Handle* h = static_cast<Handle*>(p);
    return static_cast<int>(h->queue.size()) + (h->sending ? 1 : 0);
}

uint64_t cbms_cycle(void* p) { return static_cast<Handle*>(p)->cycle; }
uint64_t cbms_framing_errors(void* p) { return static_cast<Handle*>(p)->framing_errors; }
uint32_t cbms_bad_frames(void* p) { return static_cast<Handle*>(p)->top->bad_frames; }

}  // extern "C"
