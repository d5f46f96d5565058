//! DBSCAN clustering of radar points (Ester et al. 1996), as the radar's on-chip tracker does
//! before association (thesis 3.1.3).

/// Cluster label of each point: `Some(cluster index)` or `None` for noise.
///
/// `points` are 2-D positions (m) in any one frame; `eps_m` is the neighbourhood radius and
/// `min_points` the core-point threshold (the point itself included). O(n^2): radar frames hold
/// at most a few hundred points.
///
/// ```
/// use infraloc_core::passive::dbscan::dbscan;
/// let pts = [[0.0, 0.0], [0.1, 0.0], [0.0, 0.1], [10.0, 10.0]];
/// let labels = dbscan(&pts, 0.5, 2);
/// assert_eq!(labels, vec![Some(0), Some(0), Some(0), None]);
/// ```
pub fn dbscan(points: &[[f64; 2]], eps_m: f64, min_points: usize) -> Vec<Option<usize>> {
    let n = points.len();
    let eps2 = eps_m * eps_m;
    let neighbours = |i: usize| -> Vec<usize> {
        (0..n)
            .filter(|&j| {
                let dx = points[i][0] - points[j][0];
                let dy = points[i][1] - points[j][1];
                dx * dx + dy * dy <= eps2
            })
            .collect()
    };
    let mut labels: Vec<Option<usize>> = vec![None; n];
    let mut visited = vec![false; n];
    let mut cluster = 0;
    for i in 0..n {
        if visited[i] {
            continue;
        }
        visited[i] = true;
        let nb = neighbours(i);
        if nb.len() < min_points {
            continue; // noise unless reached from a core point later
        }
        labels[i] = Some(cluster);
        let mut queue = nb;
        while let Some(j) = queue.pop() {
            if labels[j].is_none() {
                labels[j] = Some(cluster);
            }
            if visited[j] {
                continue;
            }
            visited[j] = true;
            let nbj = neighbours(j);
            if nbj.len() >= min_points {
                queue.extend(nbj);
            }
        }
        cluster += 1;
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separates_two_blobs_and_noise() {
        let mut pts = Vec::new();
        for k in 0..5 {
            pts.push([k as f64 * 0.2, 0.0]);
            pts.push([20.0 + k as f64 * 0.2, 5.0]);
        }
        pts.push([50.0, 50.0]);
        let l = dbscan(&pts, 0.3, 3);
        assert_eq!(l[0], Some(0));
        assert_eq!(l[1], Some(1));
        assert!(l.iter().step_by(2).take(5).all(|x| *x == Some(0)));
        assert_eq!(l[10], None);
        assert!(dbscan(&[], 1.0, 1).is_empty());
    }
}
