% Baseline of bench_identification: the Welch H1 estimate (Hann, 16384 points, 50 % overlap) of a
% 600 s, 1024 Hz record as a plain GNU Octave script (core fft only). Usage:
%   octave-cli identification_baseline.m RECORD.csv
% Prints "seconds S" and "H BIN RE IM" for a few bins, which bench_identification compares.
args = argv();
data = dlmread(args{1}, ',', 1, 0);
u = data(:, 2); y = data(:, 3);
L = 16384; hop = L / 2;
w = 0.5 - 0.5 * cos(2 * pi * (0:L-1)' / L);
tic;
K = 1 + floor((numel(u) - L) / hop);
suu = zeros(L/2 + 1, 1); syu = zeros(L/2 + 1, 1);
for s = 0:K-1
  idx = s * hop + (1:L);
  U = fft((u(idx) - mean(u(idx))) .* w);
  Y = fft((y(idx) - mean(y(idx))) .* w);
  U = U(1:L/2+1); Y = Y(1:L/2+1);
  suu += abs(U).^2;
  syu += Y .* conj(U);
end
H = syu ./ suu;
printf("seconds %.6f\n", toc);
for b = [16 80 160 320 480]
  printf("H %d %.12g %.12g\n", b, real(H(b + 1)), imag(H(b + 1)));
end
