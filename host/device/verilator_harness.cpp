// C interface to a Verilated cbm_machine, loaded by host/device/verilator.py with ctypes.
//
// cbm_command() drives one command of the host protocol exactly as host/device/sim_driver.py's
// MachineDriver does in Amaranth's simulator: it offers the command's words on cmd back to
// back, keeps rsp.ready high, samples every output in the cycle before the clock edge, and
// returns the response packet with the cycle the command word was accepted and the cycle
// done was high.  Returns the number of response words, -1 on timeout, -2 if the packet is
// longer than the buffer.
#include <cstdint>
#include "Vcbm_machine.h"
#include "verilated.h"

namespace {
struct Handle {
    VerilatedContext* ctx;
    Vcbm_machine* top;
    uint64_t cycle;
};
}

extern "C" {

void* cbm_new() {
    Handle* h = new Handle;
    h->ctx = new VerilatedContext;
    h->top = new Vcbm_machine(h->ctx);
    h->cycle = 0;
    Vcbm_machine* t = h->top;
    t->clk = 0;
    t->rst = 0;
    t->cmd___05Fvalid = 0;
    t->cmd___05Fpayload = 0;
    t->rsp___05Fready = 1;
    t->eval();
    return h;
}

void cbm_free(void* p) {
    Handle* h = static_cast<Handle*>(p);
    h->top->final();
    delete h->top;
    delete h->ctx;
    delete h;
}

uint64_t cbm_cycle(void* p) { return static_cast<Handle*>(p)->cycle; }

int cbm_command(void* p, const uint32_t* words, int n_words, uint32_t* resp, int max_resp,
                uint64_t max_cycles, uint64_t* accepted, uint64_t* done) {
    Handle* h = static_cast<Handle*>(p);
    Vcbm_machine* t = h->top;
    const uint64_t none = ~0ull, start = h->cycle;
    int sent = 0, got = 0;
    *accepted = none;
    *done = none;
    t->cmd___05Fvalid = 1;
    t->cmd___05Fpayload = words[0];
    for (;;) {
        t->clk = 0;
        t->eval();
        const bool ready = t->cmd___05Fready, rvalid = t->rsp___05Fvalid, dn = t->done;
        const uint64_t rdata = t->rsp___05Fpayload;
        t->clk = 1;
        t->eval();
        const uint64_t c = h->cycle++;
        if (sent < n_words && ready) {
            if (sent == 0) *accepted = c;
            ++sent;
            t->cmd___05Fvalid = sent < n_words;
            t->cmd___05Fpayload = sent < n_words ? words[sent] : 0;
        }
        if (dn && *done == none) *done = c;
        if (rvalid) {
            if (got >= max_resp) return -2;
            resp[got++] = static_cast<uint32_t>(rdata);
            if (rdata >> 32) break;
        }
        if (h->cycle - start > max_cycles) return -1;
    }
    t->clk = 0;
    t->eval();
    return got;
}

// cbm_stream() offers n_words words on cmd back to back (several commands, for a module
// array: hdl/modules.py) with rsp.ready high, and collects response words until n_packets
// packets have ended (a word with last set); ends[k] is the number of words up to the end
// of packet k.  Returns the number of response words, -1 on timeout, -2 if they are more
// than max_resp.
int cbm_stream(void* p, const uint32_t* words, int n_words, uint32_t* resp, int max_resp,
               int* ends, int n_packets, uint64_t max_cycles) {
    Handle* h = static_cast<Handle*>(p);
    Vcbm_machine* t = h->top;
    const uint64_t start = h->cycle;
    int sent = 0, got = 0, packets = 0;
    t->cmd___05Fvalid = n_words > 0;
    t->cmd___05Fpayload = n_words > 0 ? words[0] : 0;
    while (packets < n_packets) {
        t->clk = 0;
        t->eval();
        const bool ready = t->cmd___05Fready, rvalid = t->rsp___05Fvalid;
        const uint64_t rdata = t->rsp___05Fpayload;
        t->clk = 1;
        t->eval();
        h->cycle++;
        if (sent < n_words && ready) {
            ++sent;
            t->cmd___05Fvalid = sent < n_words;
            t->cmd___05Fpayload = sent < n_words ? words[sent] : 0;
        }
        if (rvalid) {
            if (got >= max_resp) return -2;
            resp[got++] = static_cast<uint32_t>(rdata);
            if (rdata >> 32) ends[packets++] = got;
        }
        if (h->cycle - start > max_cycles) return -1;
    }
    t->clk = 0;
    t->eval();
    return got;
}

}  // extern "C"
