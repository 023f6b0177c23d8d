import sys; sys.path.insert(0,'.')
import numpy as np
from bmodel import load
for name in sys.argv[1:]:
    A,T = load(name); F=A.shape[0]
    A = A - A.mean(1, keepdims=True)   # remove global translation
    ref = np.sqrt(((A[1:]-A[:-1])**2).sum((1,2)).mean())
    out=[]
    for L in range(2, F//2+1):
        d = np.sqrt(((A[L:]-A[:-L])**2).sum((1,2)).mean())
        out.append((d/ref, L))
    out.sort()
    print(name, F, 'best lags (dist / 1-frame dist):', [(round(a,2),L) for a,L in out[:6]])
