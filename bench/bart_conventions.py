#!/usr/bin/python3
# Checks that BART and pmcsim use one Fourier convention: `bart nufft -s` (exact DFT) against a
# numpy DTFT with sign -1 and centre N/2, and BART's default NUFFT error on the same points.
# Run in an empty folder: /usr/bin/python3 bench/bart_conventions.py
import numpy as np, subprocess
def wcfl(name, a):
    a = np.asarray(a, np.complex64)
    with open(name+'.hdr','w') as f:
        f.write('# Dimensions\n' + ' '.join(str(d) for d in (list(a.shape)+[1]*(16-a.ndim))) + '\n')
    a.T.astype(np.complex64).tofile(name+'.cfl')  # column-major
def rcfl(name):
    dims=[int(x) for x in open(name+'.hdr').read().split('\n')[1].split()]
    while len(dims)>1 and dims[-1]==1: dims.pop()
    return np.fromfile(name+'.cfl',np.complex64).reshape(dims[::-1]).T
rng=np.random.default_rng(1)
N=(32,24,8)
img=(rng.standard_normal(N)+1j*rng.standard_normal(N)).astype(np.complex64)
M=400
tr=np.stack([rng.uniform(-N[a]/2,N[a]/2-1,M) for a in range(3)])  # cycles per FOV
wcfl('img',img); wcfl('traj',tr.reshape(3,M,1))
x=[np.arange(N[a])-N[a]//2 for a in range(3)]
def dtft(sign):
    out=np.zeros(M,complex)
    for i in range(M):
        ph=[np.exp(sign*2j*np.pi*tr[a,i]*x[a]/N[a]) for a in range(3)]
        out[i]=np.einsum('ijk,i,j,k->',img,ph[0],ph[1],ph[2])
    return out
for opt in ['-s','']:
    subprocess.run(f'bart nufft {opt} traj img ksp',shell=True,check=True,capture_output=True)
    b=rcfl('ksp').ravel()
    for sign in (-1,1):
        r=dtft(sign); a=np.vdot(b,r)/np.vdot(b,b)
        print(opt or 'nufft', 'sign',sign,'scale',a,'err',np.linalg.norm(a*b-r)/np.linalg.norm(r))
