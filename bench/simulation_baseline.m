% Baseline for bench_simulation: the same discrete virtual-RTHS loop as rths (central-difference
% numerical substructure, stiffness specimen, compensator difference equation, exact ZOH servo of
% Eq. 22 from the control package's c2d) written as a plain Octave loop. Inputs from the
% environment: RTHS_RECORD (a file of ground accelerations [m/s^2], one a line, at 2000 Hz),
% RTHS_RATIO, RTHS_FN, RTHS_COMP_NUM / RTHS_COMP_DEN (compensator coefficients of z^0, z^-1, ...).
% Prints the peak desired and achieved displacements and the loop's elapsed time.
pkg load control
ag = load(getenv('RTHS_RECORD'));
p = str2double(getenv('RTHS_RATIO'));
fn = str2double(getenv('RTHS_FN'));
b = str2num(getenv('RTHS_COMP_NUM'));
a = str2num(getenv('RTHS_COMP_DEN'));
dt = 1 / 2000; xi = 0.02; wn = 2*pi*fn;
a3 = 954.5; a2 = 5.712e5; a1 = 1.716e8; a0 = 1.942e10;
k = a0^(1/4);  % time scaled so the state matrix is of order one
sysd = c2d(ss(tf(a0/k^4, [1 a3/k a2/k^2 a1/k^3 a0/k^4])), k*dt, 'zoh');
[Ad, Bd, Cd, Dd] = ssdata(sysd);
m = 1; c = 2*xi*wn; kk = (1-p)*wn^2;
lead = m/dt^2 + c/(2*dt);
n = numel(ag); nc = numel(a) - 1;
z = zeros(nc, 1); xs = zeros(size(Ad, 1), 1);
x = 0; xprev = 0; xm = 0; peak_d = 0; peak_m = 0;
tic;
for i = 1:n
  f = p * wn^2 * xm;
  u = -(ag(i) + f);
  xnext = (u - kk*x + m*(2*x - xprev)/dt^2 + c*xprev/(2*dt)) / lead;
  % compensator, direct form II transposed
  y = b(1)*xnext + (nc > 0) * z(1);
  for j = 1:nc-1
    z(j) = z(j+1) + b(j+1)*xnext - a(j+1)*y;
  end
  if nc > 0, z(nc) = b(nc+1)*xnext - a(nc+1)*y; end
  peak_d = max(peak_d, abs(x)); peak_m = max(peak_m, abs(xm));
  xs = Ad*xs + Bd*y;
  xm = Cd*xs;
  xprev = x; x = xnext;
end
elapsed = toc;
printf('peak_desired %.9g\npeak_achieved %.9g\nseconds %.6f\n', peak_d, peak_m, elapsed);
