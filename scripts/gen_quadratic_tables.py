#!/usr/bin/env python3
"""Prints the tables of the quadratic cells of libstm/src/mesh.c (edges, 3D faces cut
into linear pieces, 2D tiles) from the linear tables and VTK's point order; mesh.c holds
its output, wrapped.  tests/test_quadratic.cpp checks the tables (edge counts, every
piece outward and the pieces of a cell closing its surface)."""
# linear tables (VTK order, same as mesh.c)
tet_e=[(0,1),(1,2),(2,0),(0,3),(1,3),(2,3)]
hex_e=[(0,1),(1,2),(2,3),(3,0),(4,5),(5,6),(6,7),(7,4),(0,4),(1,5),(2,6),(3,7)]
wed_e=[(0,1),(1,2),(2,0),(3,4),(4,5),(5,3),(0,3),(1,4),(2,5)]
pyr_e=[(0,1),(1,2),(2,3),(3,0),(0,4),(1,4),(2,4),(3,4)]
tet_f=[(0,1,3),(1,2,3),(2,0,3),(0,2,1)]
hex_f=[(0,4,7,3),(1,2,6,5),(0,1,5,4),(3,7,6,2),(0,3,2,1),(4,5,6,7)]
wed_f=[(0,1,2),(3,5,4),(0,3,4,1),(1,4,5,2),(0,2,5,3)]
pyr_f=[(0,3,2,1),(0,1,4),(1,2,4),(2,3,4),(3,0,4)]
def mid(edges,nc,a,b):
    for i,(x,y) in enumerate(edges):
        if (x,y)==(a,b) or (x,y)==(b,a): return nc+i
    raise Exception((a,b))
def split(face,m,centre=None):
    n=len(face)
    if n==3:
        a,b,c=face; ab,bc,ca=m(a,b),m(b,c),m(c,a)
        if centre is None:
            return [(a,ab,ca),(ab,b,bc),(ca,bc,c),(ab,bc,ca)]
        e=centre
        return [(a,ab,e,ca),(ab,b,bc,e),(e,bc,c,ca)]
    a,b,c,d=face; ab,bc,cd,da=m(a,b),m(b,c),m(c,d),m(d,a)
    if centre is None:
        return [(a,ab,da),(ab,b,bc),(bc,c,cd),(cd,d,da),(ab,bc,cd,da)]
    e=centre
    return [(a,ab,e,da),(ab,b,bc,e),(e,bc,c,cd),(da,e,cd,d)]
def edges_split(edges,nc):
    out=[]
    for i,(a,b) in enumerate(edges):
        out+= [(a,nc+i),(nc+i,b)]
    return out
def fmt4(name,faces):
    s="static const uint8_t %s[%d][4] = {"%(name,len(faces))
    items=[]
    for f in faces:
        f=list(f)+[255]*(4-len(f)); items.append("{%s}"%", ".join(map(str,f)))
    return s+", ".join(items)+"};"
def fmt2(name,es):
    return "static const uint8_t %s[%d][2] = {"%(name,len(es))+", ".join("{%d, %d}"%e for e in es)+"};"
out={}
# 3D
for nm,E,F,nc in [("qtetra",tet_e,tet_f,4),("qhex",hex_e,hex_f,8),("qwedge",wed_e,wed_f,6),("qpyramid",pyr_e,pyr_f,5)]:
    m=lambda a,b,E=E,nc=nc: mid(E,nc,a,b)
    faces=[]
    for f in F: faces+=split(f,m)
    print(fmt2(nm+"_edges",edges_split(E,nc)))
    print(fmt4(nm+"_faces",faces))
# triquadratic hex
m=lambda a,b: mid(hex_e,8,a,b)
faces=[]; es=edges_split(hex_e,8)
for i,f in enumerate(hex_f):
    faces+=split(f,m,20+i)
    for k in range(4): es.append((20+i, m(f[k],f[(k+1)%4])))
for i in range(6): es.append((26,20+i))
print(fmt2("triqhex_edges",es)); print(fmt4("triqhex_faces",faces))
# 2D
tri_e=[(0,1),(1,2),(2,0)]; quad_e=[(0,1),(1,2),(2,3),(3,0)]
m=lambda a,b: mid(tri_e,3,a,b)
print(fmt2("qtri_edges",edges_split(tri_e,3))); print(fmt4("qtri_tiles",split((0,1,2),m)))
es=edges_split(tri_e,3)+[(6,3),(6,4),(6,5)]
print(fmt2("biqtri_edges",es)); print(fmt4("biqtri_tiles",split((0,1,2),m,6)))
m=lambda a,b: mid(quad_e,4,a,b)
print(fmt2("qquad_edges",edges_split(quad_e,4))); print(fmt4("qquad_tiles",split((0,1,2,3),m)))
es=edges_split(quad_e,4)+[(8,4),(8,5),(8,6),(8,7)]
print(fmt2("biqquad_edges",es)); print(fmt4("biqquad_tiles",split((0,1,2,3),m,8)))
print(fmt2("qedge_edges",[(0,2),(2,1)]))
