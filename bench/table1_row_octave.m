## Baseline for bench_monte_carlo: one row of Table 1 with GNU Octave's control package, the way
## the paper's kind of script would do it (tf, feedback, isstable), one closed loop per sample.
## Usage: octave-cli -q --eval "table1_row_octave([a3 a2 a1 a0], fn_hz, xi, [ratios], samples, seed)"
## Prints one line: "octave checks=<n> seconds=<CPU seconds> unstable=<u1,u2,...> wall=<s>". CPU time, because
## the benchmark machine is shared; wall time is printed too.
function table1_row_octave (servo, fn_hz, xi, ratios, samples, seed)
  pkg load control
  rand ("seed", seed);
  wn = 2 * pi * fn_hz;
  a = servo(:)';
  unstable = zeros (size (ratios));
  tic;
  t0 = cputime ();
  for c = 1:numel (ratios)
    p = ratios(c);
    Gns = tf (p * wn^2, [1, 2 * xi * wn, (1 - p) * wn^2]);  # numerical substructure with the specimen (Eq. 11)
    for i = 1:samples
      m = a .* (1 + 0.1 * (2 * rand (1, 4) - 1));          # each coefficient uniform in +/-10 % (Eq. 13)
      G = tf (m(4), [1, m]);                                # servo model, Eq. 1
      T = feedback (Gns * G, 1);
      unstable(c) += ! isstable (T);
    endfor
  endfor
  t = cputime () - t0;
  wall = toc;
  printf ("octave checks=%d seconds=%.6f unstable=%s wall=%.6f\n", samples * numel (ratios), t, strjoin (arrayfun (@(u) sprintf ("%d", u), unstable, "UniformOutput", false), ","), wall);
endfunction
