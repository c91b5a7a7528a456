% Baseline for bench_margin: the nominal stiffness margin of Eq. (12) by bisection on
% isstable(feedback(...)) with GNU Octave's control package, at the natural frequencies given
% in the environment variable RTHS_FN (comma-separated, Hz). Prints "fn margin" lines and the
% elapsed time per natural frequency.
pkg load control
fns = str2num(getenv('RTHS_FN'));
a3 = 714.5; a2 = 3.393e5; a1 = 6.469e7; a0 = 5.659e9; xi = 0.02;
s = tf('s');
Gs = a0 / (s^4 + a3*s^3 + a2*s^2 + a1*s + a0);
tic;
for fn = fns
  wn = 2*pi*fn;
  stable = @(p) isstable(feedback(p*wn^2*Gs / (s^2 + 2*xi*wn*s + (1-p)*wn^2), 1));
  if stable(1)
    m = 1;
  else
    lo = 0; hi = 1;
    for it = 1:30
      mid = (lo + hi) / 2;
      if stable(mid), lo = mid; else, hi = mid; end
    end
    m = lo;
  end
  printf('%g %.6f\n', fn, m);
end
printf('seconds_per_fn %.6f\n', toc / numel(fns));
