params = Parameters()
params.add('dome_rx', 12.0, min=6.0, max=18.0, semantic_type='dome_radius_x')
params.add('dome_ry', 8.0, min=4.0, max=12.0, semantic_type='dome_radius_y')
params.add('dome_rz', 6.0, min=3.0, max=10.0, semantic_type='dome_radius_z')
params.add('dome_z', 10.0, min=5.0, max=20.0, expression='wedge_height', semantic_type='dome_height_offset')
params.add('wedge_height', 10.0, min=5.0, max=20.0, semantic_type='overall_height')
params.add('wedge_length', 40.0, min=30.0, max=60.0, semantic_type='overall_length')
params.add('wedge_top_length', 20.0, min=15.0, max=30.0, expression='wedge_length * 0.5', semantic_type='top_length')
params.add('wedge_width', 24.0, min=12.0, max=36.0, semantic_type='overall_width')

part = Part('sample_0000110', category='wedge_dome', parameters=params, seed=110, sample_id='sample_0000110', units='mm')
wedge = part.wedge(name='ramp', size=[params['wedge_length'], params['wedge_width'], params['wedge_height']], ltx=params['wedge_top_length'], semantic_type='ramp_body')
ellipsoid = part.ellipsoid(name='dome', radii=[params['dome_rx'], params['dome_ry'], params['dome_rz']], semantic_type='dome_cap')
moved = part.translate(name='dome_place', target=ellipsoid, offset=[0.0, 0.0, params['dome_z']], semantic_type='dome_placement')
join = part.boolean_join(name='ramp_with_dome', target=wedge, tool=moved, semantic_type='ramp_union')

__all__ = ['part']
