params = Parameters()
params.add('groove_depth', 4.0, min=1.0, max=8.0, semantic_type='groove_depth')
params.add('groove_floor', 6.0, min=1.0, max=19.0, expression='hex_height - groove_depth', semantic_type='groove_floor_height')
params.add('groove_inner', 9.0, min=5.0, max=14.0, semantic_type='groove_inner_radius')
params.add('groove_outer', 16.0, min=10.0, max=17.0, semantic_type='groove_outer_radius')
params.add('groove_top', 12.0, min=7.0, max=22.0, expression='hex_height + 2', semantic_type='groove_top_height')
params.add('hex_apothem', 17.32, min=10.392, max=25.98, expression='hex_radius * 0.866', semantic_type='hex_apothem')
params.add('hex_half', 10.0, min=6.0, max=15.0, expression='hex_radius * 0.5', semantic_type='hex_half_radius')
params.add('hex_height', 10.0, min=5.0, max=20.0, semantic_type='overall_height')
params.add('hex_radius', 20.0, min=12.0, max=30.0, semantic_type='hex_circumradius')

part = Part('sample_0000103', category='grooved_hex', parameters=params, seed=103, sample_id='sample_0000103', units='mm')
sketch = part.sketch_polygon(name='hex_outline', points=[[params['hex_radius'], 0.0], [params['hex_half'], params['hex_apothem']], [-params['hex_half'], params['hex_apothem']], [-params['hex_radius'], 0.0], [-params['hex_half'], -params['hex_apothem']], [params['hex_half'], -params['hex_apothem']]], closed=True, semantic_type='hex_profile')
extrude = part.extrude(name='hex_body', profile=sketch, height=params['hex_height'], semantic_type='hex_prism')
sketch_2 = part.sketch_polygon(name='groove_section', points=[[params['groove_inner'], params['groove_floor']], [params['groove_outer'], params['groove_floor']], [params['groove_outer'], params['groove_top']], [params['groove_inner'], params['groove_top']]], closed=True, semantic_type='groove_profile')
revolve = part.revolve(name='groove_ring', profile=sketch_2, semantic_type='groove_solid')
cut = part.boolean_cut(name='groove_cut', target=extrude, tool=revolve, semantic_type='annular_groove')

__all__ = ['part']
