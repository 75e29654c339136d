// Replays a stream of host-protocol words through cbm_machine and checks its answers.
//
// Works in any Verilog-2005 simulator (tested with Icarus Verilog 11 and the Verilog that
// `cbm verilog` writes).  Inputs, read with $readmemh from the working directory:
//   cmd.hex     N_CMD command and data words (32 bits each), sent back to back on cmd
//   expect.hex  N_RSP response words (33 bits: bit 32 is `last`), expected on rsp in order
// Parameters (iverilog: -P cbm_replay_tb.N_CMD=... ): N_CMD, N_RSP, MAX_CYCLES.
// Prints "PASS <words> words <cycles> cycles" or "FAIL ..." lines and finishes.
`timescale 1ns/1ps
module cbm_replay_tb;
  parameter N_CMD = 1;
  parameter N_RSP = 1;
  parameter MAX_CYCLES = 100000000;

  reg [31:0] cmd_mem [0:N_CMD-1];
  reg [32:0] exp_mem [0:N_RSP-1];
  initial begin
    $readmemh("cmd.hex", cmd_mem);
    $readmemh("expect.hex", exp_mem);
  end

  reg clk = 1'b0;
  always #5 clk = ~clk;

  integer ci = 0;          // next command word to send
  integer ri = 0;          // next response word expected
  integer errors = 0;
  integer cycles = 0;

  wire cmd_valid = (ci < N_CMD);
  wire [31:0] cmd_payload = cmd_valid ? cmd_mem[ci] : 32'd0;
  wire cmd_ready, rsp_valid, busy, done;
  wire [32:0] rsp_payload;

  cbm_machine dut (
    .clk(clk), .rst(1'b0),
    .cmd__payload(cmd_payload), .cmd__valid(cmd_valid), .cmd__ready(cmd_ready),
    .rsp__payload(rsp_payload), .rsp__valid(rsp_valid), .rsp__ready(1'b1),
    .busy(busy), .done(done));

  always @(posedge clk) begin
    cycles = cycles + 1;
    if (cmd_valid && cmd_ready)
      ci = ci + 1;
    if (rsp_valid) begin
      if (ri >= N_RSP) begin
        $display("FAIL unexpected response word %h after %0d words", rsp_payload, N_RSP);
        $finish;
      end
      if (rsp_payload !== exp_mem[ri]) begin
        if (errors < 10)
          $display("FAIL response word %0d: got %h, expected %h", ri, rsp_payload, exp_mem[ri]);
        errors = errors + 1;
      end
      ri = ri + 1;
      if (ri == N_RSP) begin
        if (errors == 0)
          $display("PASS %0d words %0d cycles", N_RSP, cycles);
        else
          $display("FAIL %0d of %0d response words differ", errors, N_RSP);
        $finish;
      end
    end
    if (cycles > MAX_CYCLES) begin
      $display("FAIL timeout after %0d cycles: %0d of %0d command words sent, %0d of %0d responses",
               cycles, ci, N_CMD, ri, N_RSP);
      $finish;
    end
  end
endmodule
